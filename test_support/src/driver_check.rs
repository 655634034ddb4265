//! `rodr-driver-check` as a separate process against a driver under test (the system tests'
//! `e2e_driver_check.rs` and `e2e_driver_faults.rs`).

use std::path::Path;
use std::time::Duration;

use serde_json::Value;

use crate::{bin, Proc};

/// What one run of the check gave: its JSON line, exit code and the params file it wrote.
#[derive(Debug)]
pub struct CheckRun {
    pub line: Value,
    pub code: Option<i32>,
    pub written: String,
}

/// The SCHED_FIFO priority the tests give the drivers (and the nodes beside them), as on a
/// robot; the check runs one step above ([`check_priority`]). A check on the normal scheduler
/// of a busy host answers late and cannot tell the contracts apart (README, "Putting it on your
/// robot"). 50, or `RODR_TEST_PRIORITY` (0 = the normal scheduler for all, to see that).
pub fn priority() -> u8 {
    std::env::var("RODR_TEST_PRIORITY")
        .ok()
        .and_then(|p| p.parse().ok())
        .filter(|p| *p <= 99)
        .unwrap_or(50)
}

/// The check's priority: 10 above the driver's [`priority`] (0 when that is 0). At the same
/// SCHED_FIFO priority the check waits for the driver's threads to yield: beside the rclpy
/// driver and two busy loops it then skipped 32 % of the samples in one run.
pub fn check_priority() -> u8 {
    match priority() {
        0 => 0,
        p => (p + 10).min(99),
    }
}

/// Runs the check with `--json --listen-s 2 --discovery-timeout-s 60 --write-params
/// <dir>/written.yaml --excitation-csv <dir>/excitation.csv --realtime-priority`
/// [`check_priority`]
/// and `args` on `domain`, failing at once when `driver` ends first; prints its findings.
pub fn run(dir: &Path, domain: u32, args: &[&str], driver: &Proc) -> CheckRun {
    let written = dir.join("written.yaml");
    let (w, c) = (
        written.display().to_string(),
        dir.join("excitation.csv").display().to_string(),
    );
    let priority = check_priority().to_string();
    let mut all = vec![
        "--json",
        "--realtime-priority",
        &priority,
        "--listen-s",
        "2",
        "--discovery-timeout-s",
        "60",
        "--write-params",
        &w,
        "--excitation-csv",
        &c,
    ];
    all.extend_from_slice(args);
    let mut check = Proc::spawn("check", &bin("rodr-driver-check"), &all, domain, dir);
    let status = check.wait_watching(Duration::from_secs(180), &[driver]);
    let line = check.last_json();
    for f in line["findings"].as_array().into_iter().flatten() {
        eprintln!("{} {} {}", f["verdict"], f["check"], f["detail"]);
    }
    CheckRun {
        line,
        code: status.code(),
        written: std::fs::read_to_string(&written).unwrap_or_default(),
    }
}

/// The findings of `check` in `line`: (verdict, detail).
pub fn verdicts<'a>(line: &'a Value, check: &str) -> Vec<(&'a str, &'a str)> {
    line["findings"]
        .as_array()
        .into_iter()
        .flatten()
        .filter(|f| f["check"] == check)
        .map(|f| {
            (
                f["verdict"].as_str().unwrap_or(""),
                f["detail"].as_str().unwrap_or(""),
            )
        })
        .collect()
}
