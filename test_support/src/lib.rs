//! The workspace's one set of test helpers (a dev-dependency only): the workspace binaries and
//! the Python interop peer as child processes with a ROS domain of each test's own, inside the
//! loopback-only network namespace (`launch_scripts/netns.sh`), and:
//! - [`nodes`]: helpers that know the nodes and the interop peers' output;
//! - [`bag_tools`]: `rodr-bag` and the recorder as processes; [`security`]: SROS2 keystores;
//! - [`synthetic_bag`] and [`lockstep_bag`]: bags written without DDS (a synthetic run; a
//!   lockstep run stepped in one process as the node pair does);
//! - [`in_memory`] and [`run_data`]: the former in-memory report, replay and plot data, the
//!   oracles the streaming ones are tested against;
//! - [`two_hosts`]: two network namespaces joined by a veth pair.
#![allow(clippy::unwrap_used)] // test support: a failed unwrap is a failed test

pub mod bag_tools;
pub mod driver_check;
pub mod in_memory;
pub mod lockstep_bag;
pub mod nodes;
pub mod run_data;
pub mod security;
pub mod synthetic_bag;
pub mod two_hosts;

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

/// The workspace root.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// A binary of the workspace, from the target directory of the running test executable
/// (`target/<profile>/deps/<test>` -> `target/<profile>/<name>`); build it first with
/// `cargo build --release --workspace`.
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

/// The Python interpreter of the interop venv: `$RODR_PYTHON`, else `<workspace>/.venv/bin/python`.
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

/// True inside a network namespace that has only loopback (`/proc/net/dev` follows `unshare -n`),
/// so DDS cannot leave the machine.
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

/// Call first in every DDS test: false (skip, with a message) outside the namespace, a panic
/// there if `RODR_DDS_TESTS=required` (`.ci/test.sh` sets it, so CI never skips silently).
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

/// A child process that is killed when dropped (a failing test leaves nothing behind); stdout
/// and stderr go to files.
#[derive(Debug)]
pub struct Proc {
    pub name: String,
    pub child: Option<Child>,
    pub pid: u32,
    pub stdout_path: PathBuf,
    pub stderr_path: PathBuf,
}

/// The stacks of every thread of process `pid` (gdb, at most 30 s), for the report of a process
/// that hangs; what went wrong instead when gdb cannot tell.
pub fn thread_stacks(pid: u32) -> String {
    let out = Command::new("timeout")
        .args(["30", "gdb", "-p", &pid.to_string(), "-batch", "-nx"])
        .args(["-ex", "set pagination off", "-ex", "thread apply all bt 16"])
        .stdin(Stdio::null())
        .output();
    match out {
        Ok(o) => {
            let text = String::from_utf8_lossy(&o.stdout);
            let frames: Vec<&str> = text
                .lines()
                .filter(|l| l.starts_with("Thread ") || l.starts_with('#'))
                .collect();
            if frames.is_empty() {
                format!(
                    "(gdb gave no stacks: {})",
                    String::from_utf8_lossy(&o.stderr).trim()
                )
            } else {
                frames.join("\n")
            }
        }
        Err(e) => format!("(no gdb: {e})"),
    }
}

impl Proc {
    /// Starts `program args` with ROS_DOMAIN_ID = `domain`; stdout and stderr go to
    /// `<dir>/<name>.out` and `<dir>/<name>.err`.
    pub fn spawn(name: &str, program: &Path, args: &[&str], domain: u32, dir: &Path) -> Proc {
        Proc::spawn_env(name, program, args, domain, dir, &[])
    }

    /// [`Proc::spawn`] on SCHED_FIFO `priority` (under `chrt -f`; 0 = the normal scheduler, as
    /// [`Proc::spawn`]): every thread the program starts inherits it.
    pub fn spawn_at_priority(
        name: &str,
        priority: u8,
        program: &Path,
        args: &[&str],
        domain: u32,
        dir: &Path,
    ) -> Proc {
        if priority == 0 {
            return Proc::spawn(name, program, args, domain, dir);
        }
        let p = priority.to_string();
        let mut all = vec!["-f", &p, program.to_str().unwrap()];
        all.extend_from_slice(args);
        Proc::spawn(name, Path::new("chrt"), &all, domain, dir)
    }

    /// [`Proc::spawn`] with the variables `env` set too (e.g. `ROS_SECURITY_*`).
    pub fn spawn_env(
        name: &str,
        program: &Path,
        args: &[&str],
        domain: u32,
        dir: &Path,
        env: &[(&str, &str)],
    ) -> Proc {
        let stdout_path = dir.join(format!("{name}.out"));
        let stderr_path = dir.join(format!("{name}.err"));
        // `env --default-signal=INT`: the child can take the SIGINT of [`Proc::interrupt`] even
        // where the suite itself was started with SIGINT ignored (a background job of a
        // non-interactive shell), which a program without a handler of its own would inherit.
        let child = Command::new("env")
            .arg("--default-signal=INT")
            .arg(program)
            .args(args)
            .envs(env.iter().copied())
            .env("ROS_DOMAIN_ID", domain.to_string())
            .env("ROS_LOCALHOST_ONLY", "1")
            .env("PYTHONUNBUFFERED", "1")
            .stdin(Stdio::null())
            .stdout(std::fs::File::create(&stdout_path).unwrap())
            .stderr(std::fs::File::create(&stderr_path).unwrap())
            .spawn()
            .unwrap_or_else(|e| panic!("cannot start {}: {e}", program.display()));
        wait_for_exec(child.id());
        Proc {
            name: name.to_owned(),
            pid: child.id(),
            child: Some(child),
            stdout_path,
            stderr_path,
        }
    }

    /// Waits up to `timeout` for the exit; panics (after killing) when it does not come.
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
                let stacks = thread_stacks(self.pid);
                let _ = child.kill();
                let _ = child.wait();
                self.child = None;
                panic!(
                    "{} did not finish within {timeout:?}; stderr:\n{}\nits threads when it was \
                     stopped:\n{stacks}",
                    self.name,
                    self.stderr()
                );
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// Sends SIGINT (a clean stop) and waits.
    pub fn interrupt(&mut self, timeout: Duration) -> ExitStatus {
        if self.child.is_some() {
            let _ = Command::new("kill")
                .args(["-INT", &self.pid.to_string()])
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

/// A file's text; empty when it cannot be read (not written yet).
fn read(p: &Path) -> String {
    let mut s = String::new();
    if let Ok(mut f) = std::fs::File::open(p) {
        let _ = f.read_to_string(&mut s);
    }
    s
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

/// `--ros-args -p P1 -p P2 ...` for `name:=value` parameters, as a node's argument list.
pub fn ros_args<'a>(params: impl IntoIterator<Item = &'a str>) -> Vec<&'a str> {
    let mut args = vec!["--ros-args"];
    for p in params {
        args.extend(["-p", p]);
    }
    args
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

/// Waits until `cond` holds (panics after `timeout` with `what`, the watched processes' stderr
/// and the stacks of their threads, so that a hung node names the lock it waits on), and panics
/// at once when one of `watch` ends first.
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
                .map(|p| {
                    format!(
                        "--- {} stderr:\n{}\n--- {} threads:\n{}",
                        p.name,
                        p.stderr(),
                        p.name,
                        thread_stacks(p.pid)
                    )
                })
                .collect();
            panic!(
                "timeout ({timeout:?}) waiting for {what}\n{}",
                logs.join("\n")
            );
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// PIDs (with their command lines) of the processes whose environment has
/// `ROS_DOMAIN_ID=domain`: a run's processes, wherever they were started from.
pub fn processes_in_domain(domain: u32) -> Vec<String> {
    let needle = format!("ROS_DOMAIN_ID={domain}");
    let mut found = Vec::new();
    for e in std::fs::read_dir("/proc").unwrap().flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if !name.chars().all(|c| c.is_ascii_digit()) || name == std::process::id().to_string() {
            continue;
        }
        if let Ok(env) = std::fs::read(e.path().join("environ")) {
            if env.split(|b| *b == 0).any(|kv| kv == needle.as_bytes()) {
                let cmd = std::fs::read_to_string(e.path().join("cmdline")).unwrap_or_default();
                found.push(format!("{name}: {}", cmd.replace('\0', " ")));
            }
        }
    }
    found
}

/// A fresh scratch directory `<tmp>/<prefix>-<test>-<pid>` for one test.
pub fn scratch_dir(prefix: &str, test: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("{prefix}-{test}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Serialises the DDS tests of one test binary: several 1 kHz node pairs and Python peers at
/// once would overload a 2-core machine and turn timing noise into failures.
pub fn serial() -> std::sync::MutexGuard<'static, ()> {
    static LOCK: std::sync::Mutex<()> = std::sync::Mutex::new(());
    LOCK.lock().unwrap_or_else(|e| e.into_inner())
}

/// Until `env` has put SIGINT back to its default and started the program (its `comm` is no
/// longer `env`; at most 10 s): a SIGINT sent before then would meet the disposition the suite
/// inherited and be lost where that is "ignored".
fn wait_for_exec(pid: u32) {
    let start = Instant::now();
    while start.elapsed() < Duration::from_secs(10) {
        match std::fs::read_to_string(format!("/proc/{pid}/comm")) {
            Ok(comm) if comm.trim_end() == "env" => std::thread::sleep(Duration::from_millis(1)),
            _ => return,
        }
    }
}

/// A script of the Cyclone DDS interop peer (`interop/`).
pub fn interop(script: &str) -> PathBuf {
    root().join("interop").join(script)
}

/// Starts an interop script (`echo.py`, `fake_driver.py`, ...) with the venv's Python.
pub fn spawn_py(name: &str, script: &str, args: &[&str], domain: u32, dir: &Path) -> Proc {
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
    dir: &Path,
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
    dir: &Path,
    timeout: Duration,
    watch: &[&Proc],
) -> (ExitStatus, Proc) {
    let mut p = spawn_py(name, script, args, domain, dir);
    let s = p.wait_watching(timeout, watch);
    (s, p)
}

/// The JSON objects of a JSON-lines text; a line that does not parse (the last one of a file
/// still being written) is skipped.
pub fn json_lines(text: &str) -> Vec<serde_json::Value> {
    text.lines()
        .filter_map(|l| serde_json::from_str::<serde_json::Value>(l).ok())
        .filter(serde_json::Value::is_object)
        .collect()
}

/// The `k,v0,v1` lines of a plant's `command_log_path` file: sample index and the two voltages.
pub fn parse_command_log(text: &str) -> Vec<(u64, f64, f64)> {
    text.lines()
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (
                f[0].parse().unwrap(),
                f[1].parse().unwrap(),
                f[2].parse().unwrap(),
            )
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn json_lines_skips_partial_and_non_objects() {
        let v = json_lines("{\"a\":1}\n[1,2]\n{\"b\":\n{\"c\":3}\n");
        assert_eq!(v.len(), 2);
        assert_eq!(v[0]["a"], 1);
        assert_eq!(v[1]["c"], 3);
    }

    #[test]
    fn proc_captures_output_and_reaps() {
        let dir = scratch_dir("rodr-test-support", "proc");
        let sh = Path::new("/bin/sh");
        let mut p = Proc::spawn("echo", sh, &["-c", "echo '{\"x\": 2}'"], 0, &dir);
        assert!(p.wait(Duration::from_secs(10)).success());
        assert!(p.exited());
        assert_eq!(p.last_json()["x"], 2);
        let mut slow = Proc::spawn("sleep", Path::new("/bin/sleep"), &["30"], 0, &dir);
        assert!(!slow.exited());
        assert!(slow.cpu_s().is_some());
        let s = slow.interrupt(Duration::from_secs(10));
        assert!(!s.success());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
