//! When a command acts: the actuation contract between the controller and a driver (README,
//! "the driver contract").
//!
//! Sample k is taken at t_k; the command answering it arrives some time later. A driver applies
//! it
//! - `on_arrival`: from the moment it arrives (the delay is whatever the network gives);
//! - `next_tick`: at the next sample instant t_{k+1}, as a ros2_control hardware `write()` at
//!   the next cycle does (a delay of exactly σ, whatever the network gives below σ);
//! - `fixed_delay` d: at t_k + d if it arrived by then, else on arrival (late).
//!
//! A fixed delay is what the controller's delay-aware law can rely on (`actuation_delay_s` = d,
//! or σ for `next_tick`). A period in which no command arrives keeps the previous command (the
//! driver holds it) until the driver's watchdog. In lockstep there is no network: V_{k-1} acts
//! over [t_k, t_k + d) and V_k after it, with d = 0, σ or the fixed delay.

use crate::error::PlantError;

/// The actuation mode of a driver (or of the simulated plant).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ActuationMode {
    OnArrival,
    NextTick,
    FixedDelay { delay_s: f64 },
}

impl ActuationMode {
    /// From the parameter values `actuation.mode` and `actuation.delay_s`, checked against σ.
    pub fn parse(mode: &str, delay_s: f64, sigma_s: f64) -> Result<Self, PlantError> {
        let m = match mode {
            "on_arrival" => ActuationMode::OnArrival,
            "next_tick" => ActuationMode::NextTick,
            "fixed_delay" => ActuationMode::FixedDelay { delay_s },
            other => {
                return Err(PlantError::InvalidParameter {
                    name: "actuation.mode".into(),
                    reason: format!(
                        "\"{other}\": use \"on_arrival\", \"next_tick\" or \"fixed_delay\""
                    ),
                })
            }
        };
        if !(delay_s.is_finite() && (0.0..=sigma_s).contains(&delay_s)) {
            return Err(PlantError::InvalidParameter {
                name: "actuation.delay_s".into(),
                reason: format!("{delay_s} must lie in [0, σ = {sigma_s}] s"),
            });
        }
        Ok(m)
    }

    /// The parameter value of the mode.
    pub fn name(&self) -> &'static str {
        match self {
            ActuationMode::OnArrival => "on_arrival",
            ActuationMode::NextTick => "next_tick",
            ActuationMode::FixedDelay { .. } => "fixed_delay",
        }
    }

    /// Lockstep (no network): the delay from sample k to the moment V_k acts, s.
    pub fn lockstep_delay_s(&self, sigma_s: f64) -> f64 {
        match self {
            ActuationMode::OnArrival => 0.0,
            ActuationMode::NextTick => sigma_s,
            ActuationMode::FixedDelay { delay_s } => *delay_s,
        }
    }

    /// Real time: a command that arrived `since_sample_ns` after the newest sample instant acts
    /// this long after that instant, ns (`since_sample_ns` in [0, σ)).
    pub fn acts_after_sample_ns(&self, since_sample_ns: i64, sigma_ns: i64) -> i64 {
        match self {
            ActuationMode::OnArrival => since_sample_ns,
            ActuationMode::NextTick => sigma_ns,
            ActuationMode::FixedDelay { delay_s } => {
                since_sample_ns.max((delay_s * 1e9).round() as i64)
            }
        }
    }

    /// Real time: whether a command that arrived `since_sample_ns` after the newest sample
    /// instant is late for this mode (only a fixed delay can be missed).
    pub fn is_late(&self, since_sample_ns: i64) -> bool {
        match self {
            ActuationMode::FixedDelay { delay_s } => {
                since_sample_ns > (delay_s * 1e9).round() as i64
            }
            _ => false,
        }
    }
}

/// Real time: the commands of a run in the order they act. Times are ns from the run's start;
/// samples are taken every σ from 0. A command answers the newest sample before it arrived and
/// acts when the mode says; of commands that act at the same instant the last to arrive wins.
/// Between commands the one in force is held.
#[derive(Debug, Clone, PartialEq)]
pub struct CommandSchedule {
    mode: ActuationMode,
    sigma_ns: i64,
    /// (acts at, arrived at, V), sorted by (acts at, arrived at).
    pending: Vec<(i64, i64, [f64; 2])>,
    current: Option<(i64, [f64; 2])>,
}

/// What the contract made of one arriving command.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Scheduled {
    /// From its sample to the moment it acts, ns.
    pub delay_ns: i64,
    /// It missed a fixed delay (acts on arrival instead).
    pub late: bool,
}

impl CommandSchedule {
    /// An empty schedule for period `sigma_ns`, room for `capacity` pending commands.
    pub fn new(mode: ActuationMode, sigma_ns: i64, capacity: usize) -> Self {
        Self {
            mode,
            sigma_ns: sigma_ns.max(1),
            pending: Vec::with_capacity(capacity),
            current: None,
        }
    }

    /// The mode.
    pub fn mode(&self) -> ActuationMode {
        self.mode
    }

    /// Queues a command that arrived at `at_ns`.
    pub fn arrive(&mut self, at_ns: i64, v: [f64; 2]) -> Scheduled {
        let sample_ns = at_ns.max(0).div_euclid(self.sigma_ns) * self.sigma_ns;
        let since = at_ns - sample_ns;
        let delay_ns = self.mode.acts_after_sample_ns(since, self.sigma_ns);
        let key = (sample_ns + delay_ns, at_ns);
        let i = self.pending.partition_point(|p| (p.0, p.1) <= key);
        self.pending.insert(i, (key.0, key.1, v));
        Scheduled {
            delay_ns,
            late: self.mode.is_late(since),
        }
    }

    /// The command in force at `t_ns` and since when, taking every pending one that acts by
    /// then; `applied(acts_ns, v)` sees each of those.
    pub fn in_force(
        &mut self,
        t_ns: i64,
        mut applied: impl FnMut(i64, [f64; 2]),
    ) -> Option<(i64, [f64; 2])> {
        let n = self.pending.partition_point(|p| p.0 <= t_ns);
        if n > 0 {
            for &(acts, _, v) in &self.pending[..n] {
                applied(acts, v);
            }
            let (acts, _, v) = self.pending[n - 1];
            self.pending.drain(..n);
            self.current = Some((acts, v));
        }
        self.current
    }
}

/// The substeps (of `substeps` per σ) of a period under the previous command, for a delay on the
/// plant's input grid σ/substeps (the instants at which its integrator can change the voltage).
/// A delay off the grid is refused rather than rounded: controller and plant must agree on it.
pub fn delay_substeps(delay_s: f64, sigma_s: f64, substeps: u32) -> Result<u32, PlantError> {
    let grid_s = sigma_s / f64::from(substeps);
    let n = delay_s / grid_s;
    if !(n.is_finite()
        && n >= 0.0
        && (n - n.round()).abs() <= 1e-6
        && n.round() <= f64::from(substeps))
    {
        let below = n.floor().max(0.0) * grid_s;
        return Err(PlantError::InvalidParameter {
            name: "actuation.delay_s".into(),
            reason: format!(
                "{delay_s} s is not on the plant's input grid σ/integrator.substeps = {grid_s} s \
                 (σ = {sigma_s} s, {substeps} substeps): use a multiple of it ({below} or {} s), \
                 or more substeps",
                below + grid_s
            ),
        });
    }
    Ok(n.round() as u32)
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn modes_act_when_their_contract_says() {
        let sigma_ns = 1_000_000;
        let fixed = ActuationMode::parse("fixed_delay", 0.0006, 0.001).unwrap();
        assert_eq!(fixed.acts_after_sample_ns(300_000, sigma_ns), 600_000);
        assert_eq!(fixed.acts_after_sample_ns(700_000, sigma_ns), 700_000);
        assert!(!fixed.is_late(600_000) && fixed.is_late(600_001));
        let next = ActuationMode::parse("next_tick", 0.0, 0.001).unwrap();
        assert_eq!(next.acts_after_sample_ns(300_000, sigma_ns), sigma_ns);
        assert_eq!(next.lockstep_delay_s(0.001), 0.001);
        let now = ActuationMode::parse("on_arrival", 0.0, 0.001).unwrap();
        assert_eq!(now.acts_after_sample_ns(300_000, sigma_ns), 300_000);
        assert_eq!(delay_substeps(0.0006, 0.001, 10).unwrap(), 6);
        assert_eq!(delay_substeps(0.001, 0.001, 10).unwrap(), 10);
        assert_eq!(delay_substeps(0.00045, 0.001, 20).unwrap(), 9);
        let off = delay_substeps(0.00045, 0.001, 10).unwrap_err().to_string();
        assert!(
            off.contains("actuation.delay_s") && off.contains("0.0001 s"),
            "{off}"
        );
        assert!(off.contains("0.0004") && off.contains("0.0005"), "{off}");
        assert!(ActuationMode::parse("soon", 0.0, 0.001).is_err());
        assert!(ActuationMode::parse("fixed_delay", 0.002, 0.001).is_err());
        assert!(ActuationMode::parse("fixed_delay", f64::NAN, 0.001).is_err());
    }

    const MS: i64 = 1_000_000;

    #[test]
    fn a_fixed_delay_schedule_acts_at_its_slot_holds_and_lets_the_newest_win() {
        let mode = ActuationMode::parse("fixed_delay", 0.0006, 0.001).unwrap();
        let mut s = CommandSchedule::new(mode, MS, 8);
        let mut applied = Vec::new();
        // Two answers to sample 1 (t = 1 ms) before its slot at 1.6 ms: the newer one acts.
        let a = s.arrive(MS + 300_000, [1.0, 1.0]);
        assert_eq!(
            a,
            Scheduled {
                delay_ns: 600_000,
                late: false
            }
        );
        s.arrive(MS + 500_000, [2.0, 2.0]);
        assert_eq!(s.in_force(MS + 599_999, |t, v| applied.push((t, v))), None);
        assert_eq!(
            s.in_force(MS + 600_000, |t, v| applied.push((t, v))),
            Some((MS + 600_000, [2.0, 2.0]))
        );
        // A late answer to sample 2 acts on arrival; nothing new after it: held.
        let late = s.arrive(2 * MS + 800_000, [3.0, 3.0]);
        assert_eq!(
            late,
            Scheduled {
                delay_ns: 800_000,
                late: true
            }
        );
        assert_eq!(
            s.in_force(5 * MS, |t, v| applied.push((t, v))),
            Some((2 * MS + 800_000, [3.0, 3.0]))
        );
        assert_eq!(
            applied.len(),
            3,
            "each queued command is seen once: {applied:?}"
        );
    }

    #[test]
    fn next_tick_and_on_arrival_schedules_act_when_their_contract_says() {
        let next = ActuationMode::parse("next_tick", 0.0, 0.001).unwrap();
        let mut s = CommandSchedule::new(next, MS, 8);
        assert_eq!(s.arrive(3 * MS + 900_000, [1.0, 0.0]).delay_ns, MS);
        assert_eq!(s.in_force(4 * MS - 1, |_, _| {}), None);
        assert_eq!(s.in_force(4 * MS, |_, _| {}), Some((4 * MS, [1.0, 0.0])));
        let now = ActuationMode::parse("on_arrival", 0.0, 0.001).unwrap();
        let mut s = CommandSchedule::new(now, MS, 8);
        s.arrive(3 * MS + 250_000, [1.0, 0.0]);
        assert_eq!(
            s.in_force(3 * MS + 250_000, |_, _| {}),
            Some((3 * MS + 250_000, [1.0, 0.0]))
        );
    }
}
