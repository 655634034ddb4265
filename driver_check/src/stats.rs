//! Quantiles of a measured distribution, as the findings report them (p50 / p99 / max).

use serde::Serialize;

/// p50, p99 and max of a set of values, and how many there were.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Spread {
    pub p50: f64,
    pub p99: f64,
    pub max: f64,
    pub n: usize,
}

impl Spread {
    /// Of `values` (finite ones; `None` when there are none). Nearest-rank quantiles.
    pub fn of(values: &[f64]) -> Option<Spread> {
        let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
        if v.is_empty() {
            return None;
        }
        v.sort_by(f64::total_cmp);
        let rank = |q: f64| v[((q * v.len() as f64).ceil() as usize).clamp(1, v.len()) - 1];
        Some(Spread {
            p50: rank(0.5),
            p99: rank(0.99),
            max: v[v.len() - 1],
            n: v.len(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_rank_quantiles() {
        let v: Vec<f64> = (1..=100).map(f64::from).collect();
        assert_eq!(
            Spread::of(&v),
            Some(Spread {
                p50: 50.0,
                p99: 99.0,
                max: 100.0,
                n: 100
            })
        );
        assert_eq!(Spread::of(&[f64::NAN]), None);
        assert_eq!(Spread::of(&[3.0]).map(|s| (s.p50, s.p99)), Some((3.0, 3.0)));
    }
}
