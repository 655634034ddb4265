//! Process helpers for the DDS tests: the workspace binaries and the Python interop peer as
//! child processes with a ROS domain of each test's own, inside the loopback-only network
//! namespace (`.ci/netns.sh`).
#![allow(dead_code, clippy::unwrap_used)]

use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

/// The workspace root.
pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// `rodr-bag` as built for this test.
pub fn rodr_bag() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_rodr-bag"))
}

/// A binary of another workspace crate, from the same target directory (build it first:
/// `cargo build --release -p rodr_controller -p arm_plant_sim`).
pub fn workspace_bin(name: &str) -> PathBuf {
    let p = rodr_bag().parent().unwrap().join(name);
    assert!(
        p.exists(),
        "{} not built: run `cargo build --release -p rodr_controller -p arm_plant_sim` first",
        p.display()
    );
    p
}

/// The interop venv's Python (`$RODR_PYTHON` overrides).
pub fn python() -> PathBuf {
    let p = std::env::var_os("RODR_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| root().join(".venv/bin/python"));
    assert!(
        p.exists(),
        "{} not found: run .ci/setup_venv.sh",
        p.display()
    );
    p
}

/// True inside a network namespace with only loopback (`/proc/net/dev` follows `unshare -n`).
pub fn in_loopback_netns() -> bool {
    let Ok(dev) = std::fs::read_to_string("/proc/net/dev") else {
        return false;
    };
    let ifaces: Vec<&str> = dev
        .lines()
        .skip(2)
        .filter_map(|l| l.split(':').next())
        .map(str::trim)
        .collect();
    !ifaces.is_empty() && ifaces.iter().all(|i| *i == "lo")
}

/// First call of every DDS test: false (skip, with a message) outside the namespace, a panic
/// there if `RODR_DDS_TESTS=required` (CI).
pub fn dds_allowed(test: &str) -> bool {
    if in_loopback_netns() {
        return true;
    }
    if std::env::var("RODR_DDS_TESTS").as_deref() == Ok("required") {
        panic!(
            "{test}: DDS tests must run inside a loopback-only network namespace (.ci/netns.sh)"
        );
    }
    eprintln!(
        "SKIP {test}: not inside a loopback-only network namespace; run it with .ci/netns.sh"
    );
    false
}

/// A child process, killed when dropped; stdout and stderr go to files.
pub struct Proc {
    pub name: String,
    pub child: Option<Child>,
    pub pid: u32,
    out: PathBuf,
    err: PathBuf,
}

impl Proc {
    pub fn spawn<S: AsRef<std::ffi::OsStr>>(
        name: &str,
        program: &Path,
        args: &[S],
        domain: u32,
        dir: &Path,
    ) -> Proc {
        let out = dir.join(format!("{name}.out"));
        let err = dir.join(format!("{name}.err"));
        let child = Command::new(program)
            .args(args)
            .env("ROS_DOMAIN_ID", domain.to_string())
            .env("ROS_LOCALHOST_ONLY", "1")
            .env("PYTHONUNBUFFERED", "1")
            .stdin(Stdio::null())
            .stdout(std::fs::File::create(&out).unwrap())
            .stderr(std::fs::File::create(&err).unwrap())
            .spawn()
            .unwrap_or_else(|e| panic!("cannot start {}: {e}", program.display()));
        Proc {
            name: name.to_owned(),
            pid: child.id(),
            child: Some(child),
            out,
            err,
        }
    }

    /// Waits for the exit; kills and panics after `timeout`.
    pub fn wait(&mut self, timeout: Duration) -> ExitStatus {
        let start = Instant::now();
        let Some(child) = self.child.as_mut() else {
            panic!("{} already reaped", self.name)
        };
        loop {
            if let Some(s) = child.try_wait().unwrap() {
                self.child = None;
                return s;
            }
            if start.elapsed() > timeout {
                let _ = child.kill();
                let _ = child.wait();
                self.child = None;
                panic!(
                    "{} did not finish within {timeout:?}; stderr:\n{}",
                    self.name,
                    self.stderr()
                );
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// SIGINT, then waits.
    pub fn interrupt(&mut self, timeout: Duration) -> ExitStatus {
        if self.child.is_some() {
            let _ = Command::new("kill")
                .args(["-INT", &self.pid.to_string()])
                .status();
        }
        self.wait(timeout)
    }

    /// SIGKILL and reap.
    pub fn kill(&mut self) {
        if let Some(mut c) = self.child.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }

    pub fn stdout(&self) -> String {
        std::fs::read_to_string(&self.out).unwrap_or_default()
    }

    pub fn stderr(&self) -> String {
        std::fs::read_to_string(&self.err).unwrap_or_default()
    }

    /// The last stdout line that is a JSON object.
    pub fn last_json(&self) -> serde_json::Value {
        let out = self.stdout();
        out.lines()
            .rev()
            .find_map(|l| {
                serde_json::from_str::<serde_json::Value>(l)
                    .ok()
                    .filter(|v| v.is_object())
            })
            .unwrap_or_else(|| {
                panic!(
                    "{}: no JSON line in stdout:\n{out}\nstderr:\n{}",
                    self.name,
                    self.stderr()
                )
            })
    }

    /// CPU time used so far (utime + stime of /proc/<pid>/stat), s; None once it has exited.
    pub fn cpu_s(&self) -> Option<f64> {
        cpu_s(self.pid)
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        self.kill();
    }
}

/// utime + stime of a process, s (clock ticks of 1/100 s, Linux's USER_HZ).
pub fn cpu_s(pid: u32) -> Option<f64> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // Fields after the command name, which is in parentheses and may hold spaces.
    let rest = &stat[stat.rfind(')')? + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    let utime: f64 = f.get(11)?.parse().ok()?;
    let stime: f64 = f.get(12)?.parse().ok()?;
    Some((utime + stime) / 100.0)
}

/// Polls `cond` until true or `timeout`.
pub fn wait_until(timeout: Duration, mut cond: impl FnMut() -> bool) -> bool {
    let start = Instant::now();
    while start.elapsed() < timeout {
        if cond() {
            return true;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    cond()
}

/// A fresh scratch directory for one test.
pub fn scratch(test: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("rodr-bags-{test}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}
