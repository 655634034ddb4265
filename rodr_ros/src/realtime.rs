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
//! with what it got. The parameters themselves are [`rodr_params::realtime`].

pub use rodr_params::realtime::{check, declared, RealtimeSettings, DEFAULT_MALLOC_ARENAS};

/// Applying [`RealtimeSettings`] to this process and its loop thread.
pub trait ApplyRealtime {
    /// Before any DDS entity exists, on the main thread: locks memory and sets SCHED_FIFO, so
    /// every thread started later inherits the priority: RustDDS's event-loop threads carry
    /// each sample too, and a busy CPU starves them otherwise (measured: with a busy loop on one
    /// core, FIFO on the control threads alone 3.3e-2 m, on every thread 3.6e-4 m).
    fn apply_to_process(&self) -> Vec<Result<String, String>>;
    /// On the loop thread itself: 1 ns timer slack (the default 50 µs makes every sleep of a
    /// periodic loop that much late) and the CPU pin.
    fn apply_to_loop_thread(&self) -> Vec<Result<String, String>>;
}

impl ApplyRealtime for RealtimeSettings {
    fn apply_to_process(&self) -> Vec<Result<String, String>> {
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

    fn apply_to_loop_thread(&self) -> Vec<Result<String, String>> {
        let mut out = vec![nix::sys::prctl::set_timerslack(1)
            .map(|()| "timer slack 1 ns".to_string())
            .map_err(|e| format!("cannot set the timer slack ({e}): sleeps may wake ~50 µs late"))];
        if let Some(cpu) = self.cpu {
            out.push(pin_to(cpu));
        }
        out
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
