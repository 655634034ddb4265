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
            "{test}: DDS tests must run inside a loopback-only network namespace (launch_scripts/netns.sh)"
        );
    }
    eprintln!(
        "SKIP {test}: not inside a loopback-only network namespace; run it with launch_scripts/netns.sh"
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

    /// True once the process has ended (or was never started): it is gone or a zombie.
    /// Takes `&self`, so a wait can watch processes whose logs its condition reads.
    pub fn exited(&self) -> bool {
        let Some(c) = &self.child else {
            return true;
        };
        match std::fs::read_to_string(format!("/proc/{}/stat", c.id())) {
            // state is the first field after "(comm)"
            Ok(stat) => stat
                .rsplit(')')
                .next()
                .is_none_or(|rest| rest.trim_start().starts_with('Z')),
            Err(_) => true,
        }
    }

    /// Like [`Proc::wait`], but panics at once when one of `watch` ends first (a node that
    /// died makes the peer wait for nothing).
    pub fn wait_watching(&mut self, timeout: Duration, watch: &[&Proc]) -> ExitStatus {
        let start = Instant::now();
        while !self.exited() && start.elapsed() < timeout {
            assert_running(watch, &self.name);
            std::thread::sleep(Duration::from_millis(20));
        }
        self.wait(Duration::from_secs(5))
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

/// Panics (with its log) if one of `procs` has ended, naming what was being waited for.
pub fn assert_running(procs: &[&Proc], waiting_for: &str) {
    for p in procs {
        if p.exited() {
            panic!(
                "{} ended while waiting for {waiting_for}; stdout:\n{}\nstderr:\n{}",
                p.name,
                p.stdout(),
                p.stderr()
            );
        }
    }
}

/// Waits until `cond` holds (panics after `timeout` with `what`), and panics at once when one of
/// `watch` ends first.
pub fn wait_for(timeout: Duration, watch: &[&Proc], what: &str, mut cond: impl FnMut() -> bool) {
    let start = Instant::now();
    loop {
        if cond() {
            return;
        }
        assert_running(watch, what);
        if start.elapsed() > timeout {
            let logs: Vec<String> = watch
                .iter()
                .map(|p| format!("--- {} stderr:\n{}", p.name, p.stderr()))
                .collect();
            panic!(
                "timeout ({timeout:?}) waiting for {what}\n{}",
                logs.join("\n")
            );
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// A scratch directory for one test.
pub fn scratch(test: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("rodr-e2e-{test}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

// ----------------------------------------------------------------------------- interop helpers

/// Serialises the DDS tests of one test binary: several 1 kHz node pairs and Python peers at
/// once would overload this 2-core machine and turn timing noise into failures.
pub fn serial() -> std::sync::MutexGuard<'static, ()> {
    static LOCK: std::sync::Mutex<()> = std::sync::Mutex::new(());
    LOCK.lock().unwrap_or_else(|e| e.into_inner())
}

/// A script of the Cyclone DDS interop peer (`interop/`).
pub fn interop(script: &str) -> PathBuf {
    root().join("interop").join(script)
}

/// Starts an interop script (`echo.py`, `fake_driver.py`, ...) with the venv's Python.
pub fn spawn_py(
    name: &str,
    script: &str,
    args: &[&str],
    domain: u32,
    dir: &std::path::Path,
) -> Proc {
    let script = interop(script);
    let mut all: Vec<&str> = vec![script.to_str().unwrap()];
    all.extend_from_slice(args);
    Proc::spawn(name, &python(), &all, domain, dir)
}

/// Runs an interop script to its end (at most `timeout`) and returns it, exited.
pub fn run_py(
    name: &str,
    script: &str,
    args: &[&str],
    domain: u32,
    dir: &std::path::Path,
    timeout: Duration,
) -> (ExitStatus, Proc) {
    run_py_watching(name, script, args, domain, dir, timeout, &[])
}

/// [`run_py`], failing at once when one of `watch` (the nodes it talks to) ends first.
pub fn run_py_watching(
    name: &str,
    script: &str,
    args: &[&str],
    domain: u32,
    dir: &std::path::Path,
    timeout: Duration,
    watch: &[&Proc],
) -> (ExitStatus, Proc) {
    let mut p = spawn_py(name, script, args, domain, dir);
    let s = p.wait_watching(timeout, watch);
    (s, p)
}

/// One `param_client.py` call (one at a time per node: see interop/README.md); panics unless it
/// completed (exit 0), and returns its JSON answer.
pub fn param_call(
    name: &str,
    node: &str,
    args: &[&str],
    domain: u32,
    dir: &std::path::Path,
    watch: &[&Proc],
) -> serde_json::Value {
    let mut all = vec!["--node", node, "--timeout", "30"];
    all.extend_from_slice(args);
    let (s, p) = run_py_watching(
        name,
        "param_client.py",
        &all,
        domain,
        dir,
        Duration::from_secs(90),
        watch,
    );
    assert!(s.success(), "param_client {args:?}: {s:?}\n{}", p.stderr());
    p.last_json()
}

/// The JSON objects of a JSON-lines text; a line that does not parse (the last one of a file
/// still being written) is skipped.
pub fn json_lines(text: &str) -> Vec<serde_json::Value> {
    text.lines()
        .filter_map(|l| serde_json::from_str::<serde_json::Value>(l).ok())
        .filter(serde_json::Value::is_object)
        .collect()
}

/// The system clock (ROS time) in Unix nanoseconds: the clock of message stamps and of the
/// writers' source timestamps.
pub fn unix_now_ns() -> i64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_nanos() as i64
}

/// A `[f64]` of a JSON array; panics on a non-number (echo.py spells NaN and ±inf as strings).
pub fn f64s(v: &serde_json::Value) -> Vec<f64> {
    v.as_array()
        .unwrap_or_else(|| panic!("not an array: {v}"))
        .iter()
        .map(|x| {
            x.as_f64()
                .unwrap_or_else(|| panic!("not a finite number: {x}"))
        })
        .collect()
}

/// `header.stamp` of an echoed JointState, Unix ns.
pub fn stamp_ns(msg: &serde_json::Value) -> i64 {
    let s = &msg["header"]["stamp"];
    s["sec"].as_i64().unwrap() * 1_000_000_000 + s["nanosec"].as_i64().unwrap()
}

/// Messages per second between the first and the last of `msgs`, by echo.py's `_recv_time`.
pub fn recv_rate_hz(msgs: &[serde_json::Value]) -> f64 {
    let t = |m: &serde_json::Value| m["_recv_time"].as_f64().unwrap();
    let (Some(a), Some(b)) = (msgs.first(), msgs.last()) else {
        return 0.0;
    };
    (msgs.len() as f64 - 1.0) / (t(b) - t(a)).max(1e-9)
}

/// Messages per second between the first and the last of `msgs`, by the writer's source time.
pub fn source_rate_hz(msgs: &[serde_json::Value]) -> f64 {
    let t = |m: &serde_json::Value| m["_source_time_ns"].as_i64().unwrap();
    let (Some(a), Some(b)) = (msgs.first(), msgs.last()) else {
        return 0.0;
    };
    (msgs.len() as f64 - 1.0) / ((t(b) - t(a)) as f64 * 1e-9).max(1e-9)
}

/// The Unix time (ns) in the first stderr line of a node's log (`[LEVEL] [sec.nsec] [node]: msg`)
/// that contains `needle`, searching from byte `from`.
pub fn log_time_ns(log: &str, from: usize, needle: &str) -> Option<i64> {
    let line = log.get(from..)?.lines().find(|l| l.contains(needle))?;
    let ts = line.split('[').nth(2)?.split(']').next()?;
    let (s, ns) = ts.split_once('.')?;
    Some(s.parse::<i64>().ok()? * 1_000_000_000 + ns.parse::<i64>().ok()?)
}

/// The real-time node pair (`use_sim_time` false, the default): plant and controller.
pub fn realtime_pair(domain: u32, dir: &std::path::Path) -> (Proc, Proc) {
    let plant = Proc::spawn("plant", &bin("arm_plant_sim"), &[], domain, dir);
    let ctl = Proc::spawn("controller", &bin("rodr_controller"), &[], domain, dir);
    (plant, ctl)
}
