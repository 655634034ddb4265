//! The real-time parameters of a node's loop thread (`realtime.*`), as ros2_control's
//! controller manager offers them: `realtime.priority` (SCHED_FIFO 1-99, 0 = the normal
//! scheduler), `realtime.cpu` (pin the thread to one CPU, -1 = any), `realtime.lock_memory`
//! (mlockall), `realtime.spin_us` (busy-wait before an expected event) and
//! `realtime.malloc_arenas` (glibc's `M_ARENA_MAX`, default 1). Applying them to the process is
//! `rodr_ros::realtime`'s.

use crate::{ParamTable, ParamValue};
use std::collections::BTreeMap;

/// What a node asks for its real-time thread.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct RealtimeSettings {
    /// SCHED_FIFO priority 1-99; 0 = off.
    pub priority: u8,
    /// The CPU to pin the thread to; None = any.
    pub cpu: Option<usize>,
    /// mlockall(MCL_CURRENT | MCL_FUTURE).
    pub lock_memory: bool,
    /// Busy-wait this long before an expected event instead of sleeping through it (a sleep on
    /// this machine wakes ~80 µs late), µs; 0 = off. In real time before a sample is due (costs
    /// up to spin/σ of a core); in lockstep after each publish, for the answer
    /// (`rodr_ros::readiness::SpinWait`).
    pub spin_us: u32,
    /// glibc malloc arenas at most (`M_ARENA_MAX`); 0 = glibc's default.
    pub malloc_arenas: u32,
}

/// The default of `realtime.malloc_arenas`.
pub const DEFAULT_MALLOC_ARENAS: i64 = 1;

/// The parameters (scheduling off, one malloc arena), all fixed after start.
pub fn table() -> ParamTable {
    ParamTable::new()
        .fixed(
            "realtime.priority",
            ParamValue::Integer(0),
            "",
            "SCHED_FIFO priority 1-99 for every thread of the node (0 = the normal scheduler)",
        )
        .fixed(
            "realtime.cpu",
            ParamValue::Integer(-1),
            "",
            "pin the loop thread to this CPU (-1 = any)",
        )
        .fixed(
            "realtime.lock_memory",
            ParamValue::Bool(false),
            "",
            "mlockall: no page faults later",
        )
        .fixed(
            "realtime.spin_us",
            ParamValue::Integer(0),
            "µs",
            "busy-wait this long before an expected event instead of sleeping through it \
             (0 = off): in real time before a sample is due, costing up to spin/σ of a core; \
             in lockstep after each publish, for the answer (a yielding spin)",
        )
        .fixed(
            "realtime.malloc_arenas",
            ParamValue::Integer(DEFAULT_MALLOC_ARENAS),
            "",
            "glibc malloc arenas at most (M_ARENA_MAX; 0 = glibc's default): one makes a node \
             3-4 MB smaller",
        )
}

/// The parameters with their defaults.
pub fn declared() -> Vec<(String, ParamValue)> {
    table().declared()
}

/// Checks one of these parameters' values (`None`: not one of them).
pub fn check(name: &str, value: &ParamValue) -> Option<Result<(), String>> {
    let r = match (name, value) {
        ("realtime.priority", ParamValue::Integer(p)) if (0..=99).contains(p) => Ok(()),
        ("realtime.priority", v) => Err(format!(
            "{v:?}: an integer 0 (off) or a SCHED_FIFO priority 1-99"
        )),
        ("realtime.cpu", ParamValue::Integer(c)) if *c >= -1 && *c < 1024 => Ok(()),
        ("realtime.cpu", v) => Err(format!("{v:?}: a CPU index >= 0, or -1 for any")),
        ("realtime.lock_memory", ParamValue::Bool(_)) => Ok(()),
        ("realtime.lock_memory", v) => Err(format!("{v:?}: true or false")),
        ("realtime.spin_us", ParamValue::Integer(us)) if (0..=100_000).contains(us) => Ok(()),
        ("realtime.spin_us", v) => Err(format!("{v:?}: microseconds 0 (off) to 100000")),
        ("realtime.malloc_arenas", ParamValue::Integer(n)) if (0..=1024).contains(n) => Ok(()),
        ("realtime.malloc_arenas", v) => Err(format!(
            "{v:?}: malloc arenas 1-1024, or 0 for glibc's default"
        )),
        _ => return None,
    };
    Some(r)
}

impl RealtimeSettings {
    /// From a node's accepted parameters (missing ones are off).
    pub fn from_params(params: &BTreeMap<String, ParamValue>) -> Self {
        let int = |n: &str| params.get(n).and_then(ParamValue::as_i64);
        RealtimeSettings {
            priority: int("realtime.priority")
                .and_then(|p| u8::try_from(p).ok())
                .unwrap_or(0)
                .min(99),
            cpu: int("realtime.cpu").and_then(|c| usize::try_from(c).ok()),
            lock_memory: params
                .get("realtime.lock_memory")
                .and_then(ParamValue::as_bool)
                .unwrap_or(false),
            spin_us: int("realtime.spin_us")
                .and_then(|u| u32::try_from(u).ok())
                .unwrap_or(0),
            malloc_arenas: int("realtime.malloc_arenas")
                .and_then(|n| u32::try_from(n).ok())
                .unwrap_or(0),
        }
    }
}

impl RealtimeSettings {
    /// The busy-wait margin.
    pub fn spin(&self) -> std::time::Duration {
        std::time::Duration::from_micros(u64::from(self.spin_us))
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn parameters_are_checked() {
        assert_eq!(
            check("realtime.priority", &ParamValue::Integer(80)),
            Some(Ok(()))
        );
        assert!(matches!(
            check("realtime.priority", &ParamValue::Integer(100)),
            Some(Err(_))
        ));
        assert!(matches!(
            check("realtime.cpu", &ParamValue::Integer(-2)),
            Some(Err(_))
        ));
        assert!(matches!(
            check("realtime.lock_memory", &ParamValue::Integer(1)),
            Some(Err(_))
        ));
        assert_eq!(check("sigma_s", &ParamValue::Double(0.001)), None);
        for (n, ok) in [
            (0, true),
            (1, true),
            (1024, true),
            (-1, false),
            (1025, false),
        ] {
            let r = check("realtime.malloc_arenas", &ParamValue::Integer(n));
            assert_eq!(r.map(|r| r.is_ok()), Some(ok), "{n}");
        }
        assert!(matches!(
            check("realtime.malloc_arenas", &ParamValue::Bool(true)),
            Some(Err(_))
        ));
        // The defaults: scheduling off, one malloc arena.
        let m: BTreeMap<String, ParamValue> = declared().into_iter().collect();
        assert_eq!(
            RealtimeSettings::from_params(&m),
            RealtimeSettings {
                malloc_arenas: 1,
                ..RealtimeSettings::default()
            }
        );
    }
}
