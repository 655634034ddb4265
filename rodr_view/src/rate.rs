//! The per-channel rate limit: at most one message per interval reaches the clients; what is
//! held back is counted. Time is passed in, never read here.

/// One channel's limit and its counts.
#[derive(Debug, Clone, PartialEq)]
pub struct RateLimit {
    interval_ns: u64,
    next_ns: Option<u64>,
    /// Messages let through.
    pub passed: u64,
    /// Messages held back.
    pub dropped: u64,
}

impl RateLimit {
    /// At most `hz` messages per second; `0` lets every message through.
    pub fn per_second(hz: f64) -> RateLimit {
        let interval_ns = if hz > 0.0 && hz.is_finite() {
            (1e9 / hz).round() as u64
        } else {
            0
        };
        RateLimit {
            interval_ns,
            next_ns: None,
            passed: 0,
            dropped: 0,
        }
    }

    /// Whether a message at `t_ns` (the caller's clock: the view passes the wall clock) goes out.
    /// A clock that goes back starts the limit again.
    pub fn admit(&mut self, t_ns: u64) -> bool {
        let due = match self.next_ns {
            None => true,
            Some(next) => t_ns >= next || next.saturating_sub(t_ns) > self.interval_ns,
        };
        if due {
            self.next_ns = Some(t_ns.saturating_add(self.interval_ns));
            self.passed += 1;
        } else {
            self.dropped += 1;
        }
        due
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn a_kilohertz_topic_at_100_hz_keeps_every_tenth() {
        let mut r = RateLimit::per_second(100.0);
        let kept: Vec<u64> = (0..1000u64)
            .map(|k| k * 1_000_000)
            .filter(|&t| r.admit(t))
            .collect();
        assert_eq!(kept.len(), 100);
        assert!(kept.windows(2).all(|w| w[1] - w[0] == 10_000_000));
        assert_eq!((r.passed, r.dropped), (100, 900));
    }

    #[test]
    fn zero_lets_everything_through() {
        let mut r = RateLimit::per_second(0.0);
        assert!((0..50).all(|_| r.admit(7)));
        assert_eq!(r.dropped, 0);
    }

    #[test]
    fn a_clock_that_goes_back_starts_again() {
        let mut r = RateLimit::per_second(10.0);
        assert!(r.admit(5_000_000_000));
        assert!(!r.admit(5_050_000_000));
        assert!(r.admit(1_000_000_000));
    }
}
