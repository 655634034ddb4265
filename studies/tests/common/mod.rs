//! Running the built `rodr-study` binary on a study file written to a temporary directory.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

#[derive(Debug)]
pub struct Ran {
    pub code: Option<i32>,
    pub stdout: String,
    pub stderr: String,
}

pub fn write_study(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).expect("write the study file");
    p
}

pub fn rodr_study(args: &[&str]) -> Ran {
    let out: Output = Command::new(env!("CARGO_BIN_EXE_rodr-study"))
        .args(args)
        .output()
        .expect("run rodr-study");
    Ran {
        code: out.status.code(),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
    }
}

/// Writes `text` as the study file `name` in `dir` and runs it (`--out DIR/out --quiet`): what it
/// said and the output directory.
pub fn run_study(dir: &Path, name: &str, text: &str) -> (Ran, PathBuf) {
    let study = write_study(dir, name, text);
    let out = dir.join("out");
    let r = rodr_study(&[
        study.to_str().expect("path"),
        "--out",
        out.to_str().expect("path"),
        "--quiet",
    ]);
    (r, out)
}

pub fn read(p: &Path) -> String {
    std::fs::read_to_string(p).expect("read an output file")
}

/// The JSON rows of rows.jsonl.
pub fn rows(dir: &Path) -> Vec<serde_json::Value> {
    read(&dir.join("rows.jsonl"))
        .lines()
        .map(|l| serde_json::from_str(l).expect("a JSON row"))
        .collect()
}
