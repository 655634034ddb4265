//! Loop statistics without allocation per sample: a fixed histogram of microseconds.

/// Histogram of durations in whole microseconds, 0 ..= `max_us` (larger values go to the last bucket).
#[derive(Debug, Clone)]
pub struct MicrosHistogram {
    buckets: Vec<u32>,
    count: u64,
    max_seen_us: u64,
}

impl MicrosHistogram {
    /// Allocates once, up front.
    pub fn new(max_us: usize) -> Self {
        Self {
            buckets: vec![0; max_us + 1],
            count: 0,
            max_seen_us: 0,
        }
    }

    /// Adds one value, µs.
    pub fn record(&mut self, us: u64) {
        let last = self.buckets.len() - 1;
        let i = usize::try_from(us).unwrap_or(last).min(last);
        self.buckets[i] = self.buckets[i].saturating_add(1);
        self.count += 1;
        self.max_seen_us = self.max_seen_us.max(us);
    }

    /// Values recorded.
    pub fn count(&self) -> u64 {
        self.count
    }

    /// The q-quantile (0..=1), µs; None if empty.
    pub fn quantile_us(&self, q: f64) -> Option<u64> {
        if self.count == 0 {
            return None;
        }
        let rank = ((q.clamp(0.0, 1.0) * self.count as f64).ceil() as u64).max(1);
        let mut seen = 0u64;
        for (i, n) in self.buckets.iter().enumerate() {
            seen += u64::from(*n);
            if seen >= rank {
                return Some(i as u64);
            }
        }
        Some(self.max_seen_us)
    }

    /// Largest value recorded, µs.
    pub fn max_us(&self) -> u64 {
        self.max_seen_us
    }

    /// Its figures for a summary line: `{"p50_us": .., "p99_us": .., "max_us": .., "n": ..}`.
    pub fn summary(&self) -> HistogramSummary {
        HistogramSummary {
            p50_us: self.quantile_us(0.5),
            p99_us: self.quantile_us(0.99),
            max_us: self.max_seen_us,
            n: self.count,
        }
    }
}

/// A histogram's figures in a node's summary line (`None`: nothing recorded).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct HistogramSummary {
    /// Median, µs.
    pub p50_us: Option<u64>,
    /// 99th percentile, µs.
    pub p99_us: Option<u64>,
    /// Largest value recorded, µs.
    pub max_us: u64,
    /// Values recorded.
    pub n: u64,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles() {
        let mut h = MicrosHistogram::new(1000);
        assert_eq!(h.quantile_us(0.5), None);
        for v in 1..=100 {
            h.record(v);
        }
        h.record(5000);
        assert_eq!(h.quantile_us(0.5), Some(51));
        assert_eq!(h.quantile_us(0.99), Some(100));
        assert_eq!(h.quantile_us(1.0), Some(1000));
        assert_eq!(h.max_us(), 5000);
        assert_eq!(h.count(), 101);
    }
}
