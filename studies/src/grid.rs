//! Expands a checked study into its runs, in a fixed order: the listed axes nest in
//! [`AxisKey::ALL`] order (first = outermost); in Monte-Carlo mode every combination of the
//! listed axes runs the same `draws` draws of the ranged axes (paired comparisons), drawn from
//! ChaCha8 seeded with `draw_seed`.

use crate::study_file::{AxisKey, AxisSpec, AxisValue, Mode, Study};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Values of some axes, in [`AxisKey::ALL`] order.
pub type Values = Vec<(AxisKey, AxisValue)>;

/// One run of the study: its position and the values of the axes the file sets.
#[derive(Debug, Clone, PartialEq)]
pub struct Point {
    /// Row number, 0-based, in grid order.
    pub index: usize,
    /// Monte-Carlo draw number (None in grid mode).
    pub draw: Option<u64>,
    /// The set axes' values, in [`AxisKey::ALL`] order.
    pub values: Values,
}

impl Point {
    /// The value of `key`, if the study sets that axis.
    pub fn get(&self, key: AxisKey) -> Option<&AxisValue> {
        self.values.iter().find(|(k, _)| *k == key).map(|(_, v)| v)
    }

    /// `key=value` for every set axis, for messages.
    pub fn describe(&self) -> String {
        let mut parts: Vec<String> = self
            .values
            .iter()
            .map(|(k, v)| format!("{}={v}", k.name()))
            .collect();
        if let Some(d) = self.draw {
            parts.push(format!("draw={d}"));
        }
        parts.join(" ")
    }
}

/// The listed axes' combinations, outermost axis first.
fn combinations(lists: &[(AxisKey, &Vec<AxisValue>)]) -> Vec<Values> {
    let mut out: Vec<Values> = vec![Vec::new()];
    for (key, values) in lists {
        out = out
            .into_iter()
            .flat_map(|prefix| {
                values.iter().map(move |v| {
                    let mut p = prefix.clone();
                    p.push((*key, v.clone()));
                    p
                })
            })
            .collect();
    }
    out
}

/// The Monte-Carlo draws of the ranged axes.
fn draws(study: &Study, n: u64, seed: u64) -> Vec<Values> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|_| {
            study
                .axes
                .iter()
                .filter_map(|(k, s)| match s {
                    AxisSpec::UniformFloat { from, to } => {
                        Some((*k, AxisValue::Float(rng.gen_range(*from..=*to))))
                    }
                    AxisSpec::UniformInt { from, to } => {
                        Some((*k, AxisValue::Int(rng.gen_range(*from..=*to))))
                    }
                    AxisSpec::List(_) => None,
                })
                .collect()
        })
        .collect()
}

/// Every run of the study, in order.
pub fn expand(study: &Study) -> Vec<Point> {
    let lists: Vec<(AxisKey, &Vec<AxisValue>)> = study
        .axes
        .iter()
        .filter_map(|(k, s)| match s {
            AxisSpec::List(v) => Some((*k, v)),
            _ => None,
        })
        .collect();
    let combos = combinations(&lists);
    let drawn: Vec<(Option<u64>, Values)> = match study.mode {
        Mode::Grid => vec![(None, Vec::new())],
        Mode::MonteCarlo {
            draws: n,
            draw_seed,
        } => draws(study, n, draw_seed)
            .into_iter()
            .enumerate()
            .map(|(i, d)| (Some(i as u64), d))
            .collect(),
    };
    let mut points = Vec::with_capacity(combos.len() * drawn.len());
    for combo in &combos {
        for (draw, d) in &drawn {
            let mut values: Values = combo.iter().chain(d.iter()).cloned().collect();
            values.sort_by_key(|(k, _)| *k);
            points.push(Point {
                index: points.len(),
                draw: *draw,
                values,
            });
        }
    }
    points
}

/// The axes that vary across the study (lists of more than one value, or drawn ranges),
/// in [`AxisKey::ALL`] order.
pub fn swept_axes(study: &Study) -> Vec<AxisKey> {
    study
        .axes
        .iter()
        .filter(|(_, s)| match s {
            AxisSpec::List(v) => v.len() > 1,
            _ => true,
        })
        .map(|(k, _)| *k)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::study_file::parse;

    #[test]
    fn the_grid_is_the_cartesian_product_in_canonical_order() {
        // Key order in the file does not matter: controller outermost, seed innermost.
        let s = parse(
            "axes: {seed: [0, 1], sigma_s: [0.001, 0.002, 0.003], controller: [rodr, pd]}",
            "t",
        )
        .expect("valid");
        let p = expand(&s);
        assert_eq!(p.len(), 12);
        assert_eq!(p[0].describe(), "controller=rodr sigma_s=0.001 seed=0");
        assert_eq!(p[1].describe(), "controller=rodr sigma_s=0.001 seed=1");
        assert_eq!(p[2].describe(), "controller=rodr sigma_s=0.002 seed=0");
        assert_eq!(p[6].describe(), "controller=pd sigma_s=0.001 seed=0");
        assert!(p
            .iter()
            .enumerate()
            .all(|(i, q)| q.index == i && q.draw.is_none()));
        assert_eq!(
            swept_axes(&s),
            [AxisKey::Controller, AxisKey::SigmaS, AxisKey::Seed]
        );
    }

    #[test]
    fn monte_carlo_draws_depend_on_the_draw_seed_only() {
        let text = |seed: u64| {
            format!(
                "mode: monte_carlo\ndraws: 4\ndraw_seed: {seed}\n\
                 axes: {{controller: [rodr, pd], payload_kg: {{from: 0, to: 5}}}}"
            )
        };
        let a = expand(&parse(&text(1), "t").expect("valid"));
        let b = expand(&parse(&text(1), "t").expect("valid"));
        let c = expand(&parse(&text(2), "t").expect("valid"));
        assert_eq!(a, b);
        assert_eq!(a.len(), 8);
        assert_ne!(a[0].get(AxisKey::PayloadKg), c[0].get(AxisKey::PayloadKg));
        assert_eq!(a[1].get(AxisKey::PayloadKg), a[5].get(AxisKey::PayloadKg));
    }
}
