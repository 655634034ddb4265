//! Clean shutdown on Ctrl-C / `kill` (notes/ros2-client.md: join the loops, stop the
//! spinner, drop nodes before the context, so peers see the node leave).

use std::sync::{atomic::AtomicBool, Arc};

use signal_hook::consts::{SIGINT, SIGTERM};

use crate::RosError;

/// A flag that becomes `true` on the first SIGINT or SIGTERM. The loops poll it and wind
/// down. A second SIGINT/SIGTERM while the flag is set exits the process at once with
/// status 1, so a hung shutdown can still be interrupted.
pub fn install_shutdown_flag() -> Result<Arc<AtomicBool>, RosError> {
    let flag = Arc::new(AtomicBool::new(false));
    for sig in [SIGINT, SIGTERM] {
        // Registered first, so it sees the flag as it was before this signal's own store.
        signal_hook::flag::register_conditional_shutdown(sig, 1, Arc::clone(&flag))
            .map_err(RosError::Signal)?;
        signal_hook::flag::register(sig, Arc::clone(&flag)).map_err(RosError::Signal)?;
    }
    Ok(flag)
}

#[cfg(test)]
mod tests {
    use std::{sync::atomic::Ordering, time::Duration};

    use super::*;

    // The only test in this binary that raises a signal: a second one would exit the process.
    #[test]
    fn sigterm_sets_the_flag() {
        let flag = install_shutdown_flag().unwrap();
        assert!(!flag.load(Ordering::SeqCst));
        signal_hook::low_level::raise(SIGTERM).unwrap();
        for _ in 0..100 {
            if flag.load(Ordering::SeqCst) {
                return;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        panic!("SIGTERM did not set the shutdown flag");
    }
}
