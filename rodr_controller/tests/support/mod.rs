//! Helpers for the end-to-end tests: the node binaries as separate processes, a ROS domain of each
//! test's own, the loopback-only network namespace, and the Python interop peer.
#![allow(dead_code, clippy::unwrap_used)]

use std::io::Read;
use std::path::PathBuf;
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

/// The workspace root.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// A binary of the workspace, built by `cargo build --release --workspace`.
pub fn bin(name: &str) -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    let dir = exe.parent().unwrap().parent().unwrap(); // target/<profile>/deps -> target/<profile>
    let p = dir.join(name);
    assert!(
        p.exists(),
        "{} not built: run `cargo build --release --workspace` first",
        p.display()
    );
    p
}

/// True inside a network namespace that has only loopback (DDS cannot leave the machine).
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

/// Call first in every DDS test: false (skip) outside the namespace, unless the suite demands it
/// (`.ci/test.sh` sets RODR_DDS_TESTS=required, so CI never skips silently).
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

/// The Python interpreter of the interop venv.
pub fn python() -> PathBuf {
    if let Some(p) = std::env::var_os("RODR_PYTHON") {
        return PathBuf::from(p);
    }
    let p = root().join(".venv/bin/python");
    assert!(
        p.exists(),
        "{} not found: run .ci/setup_venv.sh",
        p.display()
    );
    p
}

/// A child process that is killed when dropped (a failing test leaves nothing behind).
pub struct Proc {
    pub name: String,
    pub child: Option<Child>,
    pub stdout_path: PathBuf,
    pub stderr_path: PathBuf,
}

impl Proc {
    /// Starts `program args` with ROS_DOMAIN_ID = `domain`; stdout and stderr go to files in `dir`.
    pub fn spawn(
        name: &str,
        program: &std::path::Path,
        args: &[&str],
        domain: u32,
        dir: &std::path::Path,
    ) -> Proc {
        let stdout_path = dir.join(format!("{name}.out"));
        let stderr_path = dir.join(format!("{name}.err"));
        let child = Command::new(program)
            .args(args)
            .env("ROS_DOMAIN_ID", domain.to_string())
            .env("ROS_LOCALHOST_ONLY", "1")
            .env("PYTHONUNBUFFERED", "1")
            .stdin(Stdio::null())
            .stdout(std::fs::File::create(&stdout_path).unwrap())
            .stderr(std::fs::File::create(&stderr_path).unwrap())
            .spawn()
            .unwrap_or_else(|e| panic!("cannot start {}: {e}", program.display()));
        Proc {
            name: name.into(),
            child: Some(child),
            stdout_path,
            stderr_path,
        }
    }

    /// Waits up to `timeout` for the exit; panics (after killing) when it does not come.
    pub fn wait(&mut self, timeout: Duration) -> ExitStatus {
        let start = Instant::now();
        let child = self.child.as_mut().unwrap();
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

    /// Sends SIGINT (a clean stop) and waits.
    pub fn interrupt(&mut self, timeout: Duration) -> ExitStatus {
        if let Some(c) = &self.child {
            let _ = Command::new("kill")
                .args(["-INT", &c.id().to_string()])
                .status();
        }
        self.wait(timeout)
    }

    /// Sends SIGKILL (a peer that dies) and reaps it.
    pub fn kill(&mut self) {
        if let Some(mut c) = self.child.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }

    pub fn stdout(&self) -> String {
        read(&self.stdout_path)
    }

    pub fn stderr(&self) -> String {
        read(&self.stderr_path)
    }

    /// The last line of stdout that parses as a JSON object.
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
}

impl Drop for Proc {
    fn drop(&mut self) {
        self.kill();
    }
}

fn read(p: &std::path::Path) -> String {
    let mut s = String::new();
    if let Ok(mut f) = std::fs::File::open(p) {
        let _ = f.read_to_string(&mut s);
    }
    s
}

/// Waits until `cond` holds, polling; false after `timeout`.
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

/// A scratch directory for one test.
pub fn scratch(test: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("rodr-e2e-{test}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}
