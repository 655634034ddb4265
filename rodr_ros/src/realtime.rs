//! Real-time scheduling of a node's loop thread, as ros2_control's controller manager offers it:
//! `realtime.priority` (SCHED_FIFO 1-99, 0 = the normal scheduler), `realtime.cpu` (pin the
//! thread to one CPU, -1 = any) and `realtime.lock_memory` (mlockall: no page faults later);
//! and `realtime.malloc_arenas` (glibc's `M_ARENA_MAX`, default 1): each thread that allocates
//! gets a malloc arena of its own by default, and each arena keeps what it once held, so one
//! arena makes a node 3-4 MB smaller (real time at 1 kHz, three runs each: controller 21.2-21.4 →
//! 17.9-18.0 MB, plant 22.8-22.9 → 18.8-18.9 MB RSS; state age unchanged in one run; lockstep 1-6 %
//! fewer samples/s in three). 0 = glibc's
//! default (8 per core).
//!
//! Each request that the system refuses becomes a warning saying what to grant; the node goes on
//! with what it got.

use crate::ParamValue;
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
    /// this machine wakes ~80 µs late), µs; 0 = off. Costs up to spin/σ of a core.
    pub spin_us: u32,
    /// glibc malloc arenas at most (`M_ARENA_MAX`); 0 = glibc's default.
    pub malloc_arenas: u32,
}

/// The default of `realtime.malloc_arenas`.
pub const DEFAULT_MALLOC_ARENAS: i64 = 1;

/// The parameters with their defaults (scheduling off, one malloc arena).
pub fn declared() -> Vec<(String, ParamValue)> {
    vec![
        ("realtime.priority".into(), ParamValue::Integer(0)),
        ("realtime.cpu".into(), ParamValue::Integer(-1)),
        ("realtime.lock_memory".into(), ParamValue::Bool(false)),
        ("realtime.spin_us".into(), ParamValue::Integer(0)),
        (
            "realtime.malloc_arenas".into(),
            ParamValue::Integer(DEFAULT_MALLOC_ARENAS),
        ),
    ]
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

    /// Before any DDS entity exists, on the main thread: locks memory and sets SCHED_FIFO, so
    /// every thread started later inherits the priority: RustDDS's event-loop threads carry
    /// each sample too, and a busy CPU starves them otherwise (measured: with a busy loop on one
    /// core, FIFO on the control threads alone 3.3e-2 m, on every thread 3.6e-4 m).
    pub fn apply_to_process(&self) -> Vec<Result<String, String>> {
        let mut out = Vec::new();
        if self.malloc_arenas > 0 {
            out.push(limit_malloc_arenas(self.malloc_arenas));
        }
        if self.lock_memory {
            out.push(lock_memory());
        }
        if self.priority > 0 {
            out.push(set_fifo(self.priority).map(|s| format!("{s} for every thread")));
        }
        out
    }

    /// On the loop thread itself: 1 ns timer slack (the default 50 µs makes every sleep of a
    /// periodic loop that much late) and the CPU pin.
    pub fn apply_to_loop_thread(&self) -> Vec<Result<String, String>> {
        let mut out = vec![nix::sys::prctl::set_timerslack(1)
            .map(|()| "timer slack 1 ns".to_string())
            .map_err(|e| format!("cannot set the timer slack ({e}): sleeps may wake ~50 µs late"))];
        if let Some(cpu) = self.cpu {
            out.push(pin_to(cpu));
        }
        out
    }
}

impl RealtimeSettings {
    /// The busy-wait margin.
    pub fn spin(&self) -> std::time::Duration {
        std::time::Duration::from_micros(u64::from(self.spin_us))
    }
}

/// Gives the heap's free pages back to the OS (glibc's `malloc_trim(0)`, which also releases
/// free pages inside the heap, not only at its top); `true` if any were. For a long-running
/// process whose live heap is flat but whose allocations churn (the recorder: RustDDS's receive
/// buffers, a zstd context per bag file), so its RSS follows the live heap instead of the
/// fragmentation's high water. It holds the malloc lock while it walks the heap, so it is not
/// for a control loop. Elsewhere than glibc it does nothing.
#[allow(unsafe_code)]
pub fn release_free_heap() -> bool {
    #[cfg(target_env = "gnu")]
    {
        // SAFETY: malloc_trim only returns free memory to the OS; any pad value is valid.
        unsafe { libc::malloc_trim(0) == 1 }
    }
    #[cfg(not(target_env = "gnu"))]
    {
        false
    }
}

/// At most `n` glibc malloc arenas (`mallopt(M_ARENA_MAX, n)`), before the threads that would
/// create them start; elsewhere than glibc, a warning.
#[allow(unsafe_code)]
pub fn limit_malloc_arenas(n: u32) -> Result<String, String> {
    #[cfg(target_env = "gnu")]
    {
        let n_c = libc::c_int::try_from(n).map_err(|_| format!("{n} malloc arenas: too many"))?;
        // SAFETY: mallopt only sets a malloc parameter; any value is valid to pass.
        if unsafe { libc::mallopt(libc::M_ARENA_MAX, n_c) } == 1 {
            Ok(format!("at most {n} malloc arena(s)"))
        } else {
            Err(format!(
                "mallopt(M_ARENA_MAX, {n}) failed: malloc arenas unchanged"
            ))
        }
    }
    #[cfg(not(target_env = "gnu"))]
    {
        Err(format!(
            "realtime.malloc_arenas {n}: not glibc, malloc arenas unchanged"
        ))
    }
}

/// Waits until `deadline`: sleeps until `spin` before it, then busy-waits.
pub fn wait_until(deadline: std::time::Instant, spin: std::time::Duration) {
    let now = std::time::Instant::now();
    if now >= deadline {
        return;
    }
    if let Some(sleep_to) = deadline.checked_sub(spin).filter(|t| *t > now) {
        std::thread::sleep(sleep_to - now);
    }
    while std::time::Instant::now() < deadline {
        std::hint::spin_loop();
    }
}

fn lock_memory() -> Result<String, String> {
    use nix::sys::mman::{mlockall, MlockAllFlags};
    mlockall(MlockAllFlags::MCL_CURRENT | MlockAllFlags::MCL_FUTURE)
        .map(|()| "memory locked (mlockall)".to_string())
        .map_err(|e| {
            format!(
                "realtime.lock_memory: mlockall failed ({e}); grant CAP_IPC_LOCK or raise \
                 `ulimit -l` (docker: --cap-add IPC_LOCK --ulimit memlock=-1)"
            )
        })
}

fn pin_to(cpu: usize) -> Result<String, String> {
    use nix::sched::{sched_setaffinity, CpuSet};
    use nix::unistd::Pid;
    let mut set = CpuSet::new();
    set.set(cpu)
        .map_err(|e| format!("realtime.cpu: CPU {cpu} cannot be named here ({e})"))?;
    sched_setaffinity(Pid::from_raw(0), &set)
        .map(|()| format!("thread pinned to CPU {cpu}"))
        .map_err(|e| {
            format!(
                "realtime.cpu: cannot pin to CPU {cpu} ({e}); this machine has {} CPU(s) in \
                 this process's set",
                std::thread::available_parallelism().map_or(1, |n| n.get())
            )
        })
}

fn set_fifo(priority: u8) -> Result<String, String> {
    use thread_priority::unix::{
        set_thread_priority_and_policy, thread_native_id, RealtimeThreadSchedulePolicy,
        ThreadSchedulePolicy,
    };
    use thread_priority::ThreadPriority;
    set_thread_priority_and_policy(
        thread_native_id(),
        ThreadPriority::from_posix(thread_priority::ScheduleParams {
            sched_priority: i32::from(priority),
        }),
        ThreadSchedulePolicy::Realtime(RealtimeThreadSchedulePolicy::Fifo),
    )
    .map(|()| format!("SCHED_FIFO priority {priority}"))
    .map_err(|e| {
        format!(
            "realtime.priority {priority}: SCHED_FIFO refused ({e:?}); grant CAP_SYS_NICE, or \
             raise `ulimit -r` to {priority} (/etc/security/limits.conf rtprio), or docker \
             --cap-add SYS_NICE --ulimit rtprio={priority}; running on the normal scheduler"
        )
    })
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

    #[test]
    fn the_malloc_arenas_are_limited_before_the_rest() {
        let s = RealtimeSettings {
            malloc_arenas: 2,
            ..RealtimeSettings::default()
        };
        let done = s.apply_to_process();
        assert_eq!(done.len(), 1, "{done:?}");
        #[cfg(target_env = "gnu")]
        assert_eq!(done[0], Ok("at most 2 malloc arena(s)".to_string()));
        // glibc's default: nothing to do.
        assert!(RealtimeSettings::default().apply_to_process().is_empty());
    }

    #[test]
    fn a_cpu_that_does_not_exist_is_a_warning_not_a_panic() {
        let r = RealtimeSettings {
            cpu: Some(1000),
            ..RealtimeSettings::default()
        }
        .apply_to_loop_thread();
        assert_eq!(r.len(), 2);
        assert!(r[1].as_ref().unwrap_err().contains("realtime.cpu"), "{r:?}");
    }
}
