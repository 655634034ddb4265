//! Which real-time samples the law is stepped on (DESIGN.md, "Time: two modes", real time).
//!
//! In real time the controller steps the law once per *new* sample, as soon as it arrives, at the
//! time of its stamp: t = stamp − the first sample's stamp, in the driver's clock, so the law and
//! the arm agree on when each sample was taken. Between two consecutive samples the law expects
//! one σ (eq. 24 reads one period of motion); the stream classifies each arrival against that:
//! - the next sample (one σ later, within half a σ): step;
//! - a sample after a gap (two or more σ: a lost or late message, a stalled driver): step, but
//!   the law must not read the gap as uncertainty ([`Arrival::Step::periods`] > 1);
//! - the same stamp again, or one less than half a σ after the previous (a repeated message, a
//!   driver faster than 1/σ): not stepped, so a frozen state cannot wind the law up;
//! - a stamp before the previous one, or too far ahead of this clock: refused.
//!
//! Pure: the caller passes the stamps and the time now; nothing is read from a clock here.

/// What to do with an arriving sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Arrival {
    /// Step the law at `t_s`; `periods` σ since the previous stepped sample (1 = none missed;
    /// 0 for the first).
    Step { t_s: f64, periods: i64 },
    /// Less than half a σ after the previous stepped sample (`dt_ns`; 0 = the same stamp).
    TooSoon { dt_ns: i64 },
    /// Stamped before the previous stepped sample.
    Backwards { previous_ns: i64 },
    /// Stamped this far ahead of the clock now (beyond the allowed lead).
    Future { ahead_ns: i64 },
}

/// The real-time sample stream of one controller.
#[derive(Debug, Clone, PartialEq)]
pub struct SampleStream {
    sigma_ns: i64,
    max_future_ns: i64,
    origin_ns: Option<i64>,
    last_ns: Option<i64>,
}

impl SampleStream {
    /// A stream for period σ (ns) that refuses stamps more than `max_future_ns` ahead.
    pub fn new(sigma_ns: i64, max_future_ns: i64) -> Self {
        Self {
            sigma_ns: sigma_ns.max(1),
            max_future_ns,
            origin_ns: None,
            last_ns: None,
        }
    }

    /// The stamp of the first stepped sample: the trajectory's t = 0, ns.
    pub fn origin_ns(&self) -> Option<i64> {
        self.origin_ns
    }

    /// Classifies a sample stamped `stamp_ns` arriving when this clock reads `now_ns`; a
    /// [`Arrival::Step`] becomes the previous sample.
    pub fn accept(&mut self, stamp_ns: i64, now_ns: i64) -> Arrival {
        let ahead_ns = stamp_ns.saturating_sub(now_ns);
        if ahead_ns > self.max_future_ns {
            return Arrival::Future { ahead_ns };
        }
        let periods = match self.last_ns {
            None => 0,
            Some(prev) if stamp_ns < prev => return Arrival::Backwards { previous_ns: prev },
            Some(prev) => {
                let dt_ns = stamp_ns - prev;
                let periods = crate::sampling::sample_index(dt_ns, self.sigma_ns);
                if periods == 0 {
                    return Arrival::TooSoon { dt_ns };
                }
                periods
            }
        };
        let origin = *self.origin_ns.get_or_insert(stamp_ns);
        self.last_ns = Some(stamp_ns);
        Arrival::Step {
            t_s: (stamp_ns - origin) as f64 * 1e-9,
            periods,
        }
    }

    /// The instant (ns, the driver's clock) that the law's time `t_s` stands for.
    pub fn stamp_of(&self, t_s: f64) -> i64 {
        self.origin_ns.unwrap_or(0) + (t_s * 1e9).round() as i64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: i64 = 1_000_000;

    #[test]
    fn steps_each_new_sample_at_its_stamp() {
        let mut s = SampleStream::new(MS, 50 * MS);
        let t0 = 1_700_000_000_000_000_000;
        assert_eq!(
            s.accept(t0, t0 + 300_000),
            Arrival::Step {
                t_s: 0.0,
                periods: 0
            }
        );
        assert_eq!(
            s.accept(t0 + MS + 7_000, t0 + 2 * MS),
            Arrival::Step {
                t_s: 0.001007,
                periods: 1
            }
        );
        assert_eq!(s.stamp_of(0.001007), t0 + MS + 7_000);
    }

    #[test]
    fn a_repeated_or_early_sample_is_not_stepped() {
        let mut s = SampleStream::new(MS, 50 * MS);
        assert!(matches!(s.accept(10 * MS, 10 * MS), Arrival::Step { .. }));
        assert_eq!(s.accept(10 * MS, 11 * MS), Arrival::TooSoon { dt_ns: 0 });
        assert_eq!(
            s.accept(10 * MS + 400_000, 11 * MS),
            Arrival::TooSoon { dt_ns: 400_000 }
        );
        // The previous stepped sample is still the reference.
        assert!(matches!(
            s.accept(11 * MS, 12 * MS),
            Arrival::Step { periods: 1, .. }
        ));
    }

    #[test]
    fn gaps_backwards_and_future_stamps_are_told_apart() {
        let mut s = SampleStream::new(MS, 50 * MS);
        assert!(matches!(s.accept(10 * MS, 10 * MS), Arrival::Step { .. }));
        assert!(matches!(
            s.accept(13 * MS, 13 * MS),
            Arrival::Step { periods: 3, .. }
        ));
        assert_eq!(
            s.accept(12 * MS, 13 * MS),
            Arrival::Backwards {
                previous_ns: 13 * MS
            }
        );
        assert_eq!(
            s.accept(80 * MS, 14 * MS),
            Arrival::Future { ahead_ns: 66 * MS }
        );
    }
}
