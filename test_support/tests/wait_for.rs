//! A wait that times out says what it waited for, with each watched process's stderr and the
//! stacks of its threads (a hung node names the lock it waits on).

#![allow(clippy::unwrap_used)] // tests: a failed unwrap is a failed test

use std::path::Path;
use std::time::Duration;

use test_support::{scratch_dir, wait_for, Proc};

#[test]
fn a_wait_that_times_out_reports_the_watched_processes_threads() {
    let dir = scratch_dir("rodr-ts", "wait-for");
    let mut p = Proc::spawn("sleeper", Path::new("/bin/sleep"), &["30"], 0, &dir);
    let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        wait_for(Duration::from_millis(200), &[&p], "nothing", || false)
    }));
    p.kill();
    let msg = r
        .err()
        .and_then(|e| e.downcast_ref::<String>().cloned())
        .unwrap_or_default();
    assert!(msg.contains("timeout (200ms) waiting for nothing"), "{msg}");
    assert!(msg.contains("--- sleeper stderr:"), "{msg}");
    assert!(msg.contains("--- sleeper threads:"), "{msg}");
    // gdb's stacks (the sleeper's one thread), or why gdb could not give them.
    assert!(msg.contains("Thread ") || msg.contains("gdb"), "{msg}");
}
