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

/// Runs the check with `--json --listen-s 2 --discovery-timeout-s 60 --write-params
/// <dir>/written.yaml --excitation-csv <dir>/excitation.csv` and `args` on `domain`, failing at
/// once when `driver` ends first; prints its findings.
pub fn run(dir: &Path, domain: u32, args: &[&str], driver: &Proc) -> CheckRun {
    let written = dir.join("written.yaml");
    let (w, c) = (
        written.display().to_string(),
        dir.join("excitation.csv").display().to_string(),
    );
    let mut all = vec![
        "--json",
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
