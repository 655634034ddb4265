//! Rate, jitter and stamps. The law expects one sample per σ (eq. 24 reads one period of motion
//! between two samples), stamped when the joints were sampled, in the controller's clock (it
//! commands 0 V while the newest state is older than `state_timeout_s`).

use crate::stats::Spread;
use crate::{Finding, Received, Verdict};

/// The stamp period must be σ within this fraction.
const PERIOD_TOLERANCE: f64 = 0.05;
/// Beyond this median offset between stamp and arrival the stamps come from another clock, s
/// (the controller's default `state_timeout_s`).
const OFFSET_LIMIT_S: f64 = 0.05;
/// A stamp this far ahead of the arrival is from the future, s.
const FUTURE_LIMIT_S: f64 = 0.001;

/// The timing checks of `samples` (in arrival order) against σ.
pub fn check(samples: &[Received], sigma_s: f64) -> Vec<Finding> {
    if samples.len() < 3 {
        return vec![Finding::new(
            "period",
            Verdict::Fail,
            format!("{} joint states: too few to measure a rate", samples.len()),
        )];
    }
    vec![
        period(samples, sigma_s),
        arrivals(samples, sigma_s),
        monotonic(samples),
        offset(samples),
    ]
}

fn diffs_s(t: impl Iterator<Item = i64>) -> Vec<f64> {
    let t: Vec<i64> = t.collect();
    t.windows(2).map(|w| (w[1] - w[0]) as f64 * 1e-9).collect()
}

fn us(x: f64) -> String {
    format!("{:.0} µs", x * 1e6)
}

/// The stamps' period against σ, and its jitter.
fn period(samples: &[Received], sigma_s: f64) -> Finding {
    let d = diffs_s(samples.iter().map(|s| s.stamp_ns));
    let Some(s) = Spread::of(&d) else {
        return Finding::new("period", Verdict::Fail, "no stamp differences".to_owned());
    };
    let jitter: Vec<f64> = d.iter().map(|x| (x - s.p50).abs()).collect();
    let j = Spread::of(&jitter).map_or(0.0, |j| j.p99);
    let figure = format!(
        "stamp period p50 {} / p99 {} / max {} (σ = {}), jitter p99 {}",
        us(s.p50),
        us(s.p99),
        us(s.max),
        us(sigma_s),
        us(j)
    );
    if (s.p50 - sigma_s).abs() > PERIOD_TOLERANCE * sigma_s {
        return Finding::new(
            "period",
            Verdict::Fail,
            format!("{figure}: the driver's period is not σ (set sigma_s, or the driver's rate)"),
        );
    }
    let verdict = if j > 0.5 * sigma_s {
        Verdict::Warn
    } else {
        Verdict::Pass
    };
    Finding::new("period", verdict, figure)
}

/// The arrivals' spacing: what the controller sees of the network and the driver's loop.
fn arrivals(samples: &[Received], sigma_s: f64) -> Finding {
    let d = diffs_s(samples.iter().map(|s| s.arrival_ns));
    let Some(s) = Spread::of(&d) else {
        return Finding::new(
            "arrivals",
            Verdict::Fail,
            "no arrival differences".to_owned(),
        );
    };
    let figure = format!(
        "arrival spacing p50 {} / p99 {} / max {}",
        us(s.p50),
        us(s.p99),
        us(s.max)
    );
    // Gaps of several σ make the law bridge them (no estimate over the gap): it works, worse.
    let verdict = if s.p99 > 5.0 * sigma_s {
        Verdict::Warn
    } else {
        Verdict::Pass
    };
    Finding::new("arrivals", verdict, figure)
}

/// Stamps that repeat or go backwards.
fn monotonic(samples: &[Received]) -> Finding {
    let (mut repeated, mut backwards) = (0usize, 0usize);
    for w in samples.windows(2) {
        match w[1].stamp_ns.cmp(&w[0].stamp_ns) {
            std::cmp::Ordering::Equal => repeated += 1,
            std::cmp::Ordering::Less => backwards += 1,
            std::cmp::Ordering::Greater => {}
        }
    }
    let figure = format!(
        "{repeated} repeated and {backwards} backward stamps in {}",
        samples.len()
    );
    let verdict = if backwards > 0 {
        Verdict::Fail
    } else if repeated > 0 {
        Verdict::Warn
    } else {
        Verdict::Pass
    };
    Finding::new("stamps_monotonic", verdict, figure)
}

/// Arrival minus stamp: the age of each state when it arrives, in this host's clock.
fn offset(samples: &[Received]) -> Finding {
    let age: Vec<f64> = samples
        .iter()
        .map(|s| (s.arrival_ns - s.stamp_ns) as f64 * 1e-9)
        .collect();
    let Some(s) = Spread::of(&age) else {
        return Finding::new("stamp_offset", Verdict::Fail, "no stamps".to_owned());
    };
    let future = age.iter().filter(|a| **a < -FUTURE_LIMIT_S).count();
    let figure = format!(
        "arrival − stamp p50 {:.3} ms / p99 {:.3} ms / max {:.3} ms; {future} of {} stamped ahead of this clock",
        s.p50 * 1e3,
        s.p99 * 1e3,
        s.max * 1e3,
        s.n
    );
    if s.p50.abs() > OFFSET_LIMIT_S || future > 0 {
        return Finding::new(
            "stamp_offset",
            Verdict::Fail,
            format!(
                "{figure}: the stamps are not this host's ROS time (another clock, or clocks not \
                 synchronised); the controller would take the states as stale or refuse them"
            ),
        );
    }
    Finding::new("stamp_offset", Verdict::Pass, figure)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(n: i64, period_ns: i64, clock_offset_ns: i64) -> Vec<Received> {
        (0..n)
            .map(|k| Received {
                stamp_ns: 1_000_000_000 + k * period_ns + clock_offset_ns,
                // Each arrives 200 µs after it was taken, with a little jitter.
                arrival_ns: 1_000_000_000 + k * period_ns + 200_000 + (k % 3) * 50_000,
                name: vec![],
                position: vec![],
                velocity: vec![],
            })
            .collect()
    }

    fn verdicts(f: &[Finding]) -> Vec<(&'static str, Verdict)> {
        f.iter().map(|f| (f.check, f.verdict)).collect()
    }

    #[test]
    fn a_driver_at_sigma_in_this_clock_passes() {
        let f = check(&run(1000, 1_000_000, 0), 0.001);
        assert!(f.iter().all(|f| f.verdict == Verdict::Pass), "{f:?}");
        assert!(f[0].detail.contains("p50 1000 µs"), "{}", f[0].detail);
    }

    #[test]
    fn a_wrong_rate_another_clock_and_backward_stamps_fail() {
        let f = check(&run(1000, 2_000_000, 0), 0.001);
        assert_eq!(f[0].verdict, Verdict::Fail, "{f:?}");
        // A driver stamping with its own boot clock: 1000 s behind.
        let f = check(&run(1000, 1_000_000, -1_000_000_000_000), 0.001);
        assert!(
            verdicts(&f).contains(&("stamp_offset", Verdict::Fail)),
            "{f:?}"
        );
        // From the future by 10 ms.
        let f = check(&run(1000, 1_000_000, 10_000_000), 0.001);
        assert!(
            verdicts(&f).contains(&("stamp_offset", Verdict::Fail)),
            "{f:?}"
        );
        let mut s = run(100, 1_000_000, 0);
        s.swap(10, 11);
        assert!(verdicts(&check(&s, 0.001)).contains(&("stamps_monotonic", Verdict::Fail)));
        let mut s = run(100, 1_000_000, 0);
        s[11].stamp_ns = s[10].stamp_ns;
        assert!(verdicts(&check(&s, 0.001)).contains(&("stamps_monotonic", Verdict::Warn)));
        assert_eq!(
            check(&run(2, 1_000_000, 0), 0.001)[0].verdict,
            Verdict::Fail
        );
    }
}
