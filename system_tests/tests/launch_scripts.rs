//! launch_scripts/{paper_sim,hardware,netns}.sh as a user runs them: options and help, the
//! domain they pick, exit statuses on signals, a recorder that dies, hangs or loses data, and a
//! Ctrl-C to the whole process group. Stand-ins for the binaries (RODR_BIN) play the failing
//! recorder; the runs over DDS use the real nodes inside the loopback-only namespace:
//! ```text
//! cargo build --release --workspace && cargo test --release -p bags --no-run
//! launch_scripts/netns.sh cargo test --release --offline -p bags --test launch_scripts
//! ```
#![allow(clippy::unwrap_used)]

use test_support::bag_tools as support;

use std::os::unix::fs::PermissionsExt;
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Duration;

use bags::Bag;
use support::*;

fn script(name: &str) -> PathBuf {
    root().join("launch_scripts").join(name)
}

/// A RODR_BIN folder: each (name, body) is a bash script, or `real` for the built binary.
fn bin_dir(dir: &Path, entries: &[(&str, &str)]) -> PathBuf {
    let b = dir.join("bin");
    std::fs::create_dir_all(&b).unwrap();
    for (name, body) in entries {
        let path = b.join(name);
        if *body == "real" {
            let real = if *name == "rodr-bag" {
                rodr_bag()
            } else {
                bin(name)
            };
            std::os::unix::fs::symlink(real, &path).unwrap();
        } else {
            std::fs::write(&path, format!("#!/usr/bin/env bash\n{body}\n")).unwrap();
            std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o755)).unwrap();
        }
    }
    b
}

/// A stand-in that notes its pid in `<bin>/<name>.pid` and sleeps (a node waiting for peers).
const SLEEPER: &str = "echo $$ > \"$0.pid\"; exec sleep 600";
/// A recorder stand-in that says what paper_sim.sh waits for (started, the controller's topics
/// matched), then sleeps.
const MATCHED_RECORDER: &str = "printf 'recording /joint_states\\n/motor_voltages: 1 publisher \
     matched\\n/rodr_controller/reference: 1 publisher matched\\n' >&2; echo $$ > \"$0.pid\"; \
     exec sleep 600";

fn pid_of(bin: &Path, name: &str) -> Option<u32> {
    std::fs::read_to_string(bin.join(format!("{name}.pid")))
        .ok()
        .and_then(|s| s.trim().parse().ok())
}

fn gone(pid: u32) -> bool {
    !Path::new(&format!("/proc/{pid}")).exists()
}

/// Runs a script to its end (panics after `timeout`): (status code, stdout, stderr).
fn run(
    cmd: &mut Command,
    name: &str,
    dir: &Path,
    timeout: Duration,
) -> (Option<i32>, String, String) {
    let out = dir.join(format!("{name}.out"));
    let err = dir.join(format!("{name}.err"));
    let child = cmd
        .stdin(Stdio::null())
        .stdout(std::fs::File::create(&out).unwrap())
        .stderr(std::fs::File::create(&err).unwrap())
        .spawn()
        .unwrap();
    let mut p = Proc {
        name: name.to_owned(),
        pid: child.id(),
        child: Some(child),
        stdout_path: out,
        stderr_path: err,
    };
    let status = p.wait(timeout);
    (status.code(), p.stdout(), p.stderr())
}

#[test]
fn scripts_check_their_options_and_print_their_help() {
    let dir = scratch("script-options");
    for s in ["paper_sim.sh", "hardware.sh", "netns.sh"] {
        let (code, out, err) = run(
            Command::new(script(s)).arg("--help"),
            s,
            &dir,
            Duration::from_secs(30),
        );
        assert_eq!(code, Some(0), "{s}: {err}");
        assert!(
            out.contains(&format!("launch_scripts/{s}")),
            "{s} names itself: {out}"
        );
        for code_line in ["set -euo", "here=", "usage", "\"$"] {
            assert!(!out.contains(code_line), "{s} --help prints code: {out}");
        }
    }
    for (s, opt) in [
        ("paper_sim.sh", "--scenario"),
        ("paper_sim.sh", "--duration"),
        ("hardware.sh", "--params-file"),
    ] {
        let (code, _, err) = run(
            Command::new(script(s)).arg(opt),
            s,
            &dir,
            Duration::from_secs(30),
        );
        assert_eq!(code, Some(2), "{s} {opt}: {err}");
        assert!(
            err.contains(&format!("{opt} needs a value")),
            "{s} {opt}: {err}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn paper_sim_picks_a_domain_ros_recommends_and_exits_143_on_sigterm() {
    let dir = scratch("script-term");
    let bin = bin_dir(
        &dir,
        &[
            ("rodr-bag", MATCHED_RECORDER),
            ("rodr_controller", SLEEPER),
            ("arm_plant_sim", SLEEPER),
        ],
    );
    let mut cmd = Command::new(script("paper_sim.sh"));
    cmd.args(["--host-network", "--out", dir.to_str().unwrap()])
        .env("RODR_BIN", &bin)
        .env_remove("ROS_DOMAIN_ID");
    let out = dir.join("paper_sim.out");
    let child = cmd
        .stdin(Stdio::null())
        .stdout(std::fs::File::create(&out).unwrap())
        .stderr(std::fs::File::create(dir.join("paper_sim.err")).unwrap())
        .spawn()
        .unwrap();
    let mut p = Proc {
        name: "paper_sim".into(),
        pid: child.id(),
        child: Some(child),
        stdout_path: out,
        stderr_path: dir.join("paper_sim.err"),
    };
    wait_for(
        Duration::from_secs(60),
        &[&p],
        "the three processes",
        || {
            ["rodr-bag", "rodr_controller", "arm_plant_sim"]
                .iter()
                .all(|n| pid_of(&bin, n).is_some())
        },
    );
    let line = p.stdout();
    let domain: u32 = line
        .split("ROS_DOMAIN_ID=")
        .nth(1)
        .and_then(|r| r.split(',').next())
        .and_then(|d| d.parse().ok())
        .unwrap_or_else(|| panic!("no domain in {line}"));
    assert!((1..=101).contains(&domain), "domain {domain}");
    Command::new("kill")
        .args(["-TERM", &p.pid.to_string()])
        .status()
        .unwrap();
    let status = p.wait(Duration::from_secs(60));
    assert_eq!(status.code(), Some(143), "{}", p.stderr());
    for n in ["rodr-bag", "rodr_controller", "arm_plant_sim"] {
        assert!(gone(pid_of(&bin, n).unwrap()), "{n} left running");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn paper_sim_starts_the_plant_only_once_the_recorder_matched_the_controller() {
    let dir = scratch("script-match");
    // A recorder that started but never matches, and a controller that dies meanwhile: the
    // script reports the controller and never starts the plant.
    let bin = bin_dir(
        &dir,
        &[
            (
                "rodr-bag",
                "echo 'recording /joint_states' >&2; echo $$ > \"$0.pid\"; exec sleep 600",
            ),
            (
                "rodr_controller",
                "echo $$ > \"$0.pid\"; sleep 1; echo 'controller: boom' >&2; exit 5",
            ),
            ("arm_plant_sim", SLEEPER),
        ],
    );
    let out = Command::new(script("paper_sim.sh"))
        .args(["--host-network", "--out", dir.to_str().unwrap()])
        .env("RODR_BIN", &bin)
        .stdin(Stdio::null())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains(
            "the controller exited with status 5 before the recorder matched the controller's \
             /motor_voltages"
        ) && err.contains("controller: boom"),
        "{err}"
    );
    assert_eq!(pid_of(&bin, "arm_plant_sim"), None, "the plant was started");
    assert!(
        gone(pid_of(&bin, "rodr-bag").unwrap()),
        "recorder left running"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn hardware_sh_stops_when_the_recorder_fails_or_dies() {
    let dir = scratch("script-hardware");
    let params = script("params/hardware-example.yaml");
    let hw = |bin: &Path, name: &str| {
        run(
            Command::new(script("hardware.sh"))
                .args(["--params-file", params.to_str().unwrap(), "--record"])
                .arg(dir.join(name))
                .env("RODR_BIN", bin),
            name,
            &dir,
            Duration::from_secs(60),
        )
    };
    // A recorder that cannot start: the controller is never started.
    let b1 = bin_dir(
        &dir.join("fails"),
        &[
            ("rodr-bag", "echo 'rodr-bag: error: boom' >&2; exit 1"),
            ("rodr_controller", SLEEPER),
        ],
    );
    let (code, _, err) = hw(&b1, "fails");
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains("recorder exited with status 1 before it started") && err.contains("boom"),
        "{err}"
    );
    assert_eq!(
        pid_of(&b1, "rodr_controller"),
        None,
        "the controller was started"
    );
    // A recorder that dies during the run: the controller is stopped.
    let b2 = bin_dir(
        &dir.join("dies"),
        &[
            ("rodr-bag", "echo 'recording /joint_states to x' >&2; while [ ! -e \"$0.stop\" ]; do sleep 0.1; done; exit 3"),
            ("rodr_controller", SLEEPER),
        ],
    );
    let stopper = {
        let b2 = b2.clone();
        std::thread::spawn(move || {
            assert!(wait_until(Duration::from_secs(60), || pid_of(
                &b2,
                "rodr_controller"
            )
            .is_some()));
            std::fs::write(b2.join("rodr-bag.stop"), "").unwrap();
        })
    };
    let (code, _, err) = hw(&b2, "dies");
    stopper.join().unwrap();
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains("the recorder exited with status 3; stopping the controller"),
        "{err}"
    );
    assert!(
        gone(pid_of(&b2, "rodr_controller").unwrap()),
        "controller left running"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

fn paper_sim(bin: Option<&Path>, out: &Path, domain: u32) -> Command {
    let mut cmd = Command::new(script("paper_sim.sh"));
    cmd.args(["--duration", "2", "--out", out.to_str().unwrap()])
        .env("ROS_DOMAIN_ID", domain.to_string());
    if let Some(b) = bin {
        cmd.env("RODR_BIN", b);
    }
    cmd
}

/// A RODR_BIN with the real nodes and a `rodr-bag` that runs `record_body` (bash; `$real` is
/// the real rodr-bag) for `record` and is the real one otherwise.
fn recorder_stand_in(dir: &Path, record_body: &str) -> PathBuf {
    let wrapper = format!(
        "real={}\nif [ \"$2\" = record ]; then\n  {record_body}\nfi\nexec \"$real\" \"$@\"",
        rodr_bag().display()
    );
    bin_dir(
        dir,
        &[
            ("rodr-bag", &wrapper),
            ("rodr_controller", "real"),
            ("arm_plant_sim", "real"),
        ],
    )
}

/// Waits until the plant of the run under `out` (started by `p`) says it started.
fn wait_run_started(p: &Proc, out: &Path) {
    wait_for(Duration::from_secs(120), &[p], "the run to start", || {
        std::fs::read_dir(out).is_ok_and(|mut d| {
            d.any(|e| {
                e.is_ok_and(|e| {
                    std::fs::read_to_string(e.path().join("logs/plant.err"))
                        .is_ok_and(|t| t.contains("starting at sample 0"))
                })
            })
        })
    });
}

/// The only run folder under `out`.
fn run_folder(out: &Path) -> PathBuf {
    let runs: Vec<PathBuf> = std::fs::read_dir(out)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.join("logs").is_dir())
        .collect();
    assert_eq!(runs.len(), 1, "{runs:?}");
    runs[0].clone()
}

#[test]
fn paper_sim_fails_when_the_recorder_lost_data() {
    if !dds_allowed("paper_sim_fails_when_the_recorder_lost_data") {
        return;
    }
    let _serial = serial();
    let dir = scratch("script-lost");
    // The real recorder, its summary line rewritten as if one command had been lost.
    let bin = recorder_stand_in(
        &dir,
        "\"$real\" \"$@\" > \"$0.json\" & pid=$!\n  trap 'kill -TERM $pid' TERM\n  \
         while kill -0 $pid 2>/dev/null; do wait $pid; done\n  wait $pid; status=$?\n  \
         sed 's#\"lost\":{}#\"lost\":{\"/motor_voltages\":1}#' \"$0.json\"\n  exit $status",
    );
    let out = dir.join("runs");
    let (code, stdout, err) = run(
        &mut paper_sim(Some(&bin), &out, 99),
        "paper_sim",
        &dir,
        Duration::from_secs(300),
    );
    assert_eq!(code, Some(1), "{stdout}\n{err}");
    assert!(
        err.contains("the bag lost data") && err.contains("/motor_voltages"),
        "{err}"
    );
    // The figures and the summary are still written.
    let run = run_folder(&out);
    assert!(run.join("summary.txt").is_file() && run.join("fig2_path.png").is_file());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn paper_sim_kills_a_recorder_that_does_not_stop() {
    if !dds_allowed("paper_sim_kills_a_recorder_that_does_not_stop") {
        return;
    }
    let _serial = serial();
    let dir = scratch("script-hung");
    // A recorder that ignores SIGTERM and SIGINT (the real one inside records, bounded).
    let bin = recorder_stand_in(
        &dir,
        "trap '' INT TERM\n  \"$real\" \"$@\" --max-duration 120 &\n  echo $! > \"$0.inner\"\n  \
         while :; do sleep 0.2; done",
    );
    let out = dir.join("runs");
    let mut cmd = paper_sim(Some(&bin), &out, 89);
    cmd.env("RODR_STOP_GRACE_S", "3");
    let (code, stdout, err) = run(&mut cmd, "paper_sim", &dir, Duration::from_secs(300));
    if let Ok(inner) = std::fs::read_to_string(bin.join("rodr-bag.inner")) {
        let _ = Command::new("kill").args(["-KILL", inner.trim()]).status();
    }
    assert_eq!(code, Some(1), "{stdout}\n{err}");
    assert!(
        err.contains("recorder did not stop within 3 s of SIGTERM: killed"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn ctrl_c_to_the_process_group_leaves_a_finished_bag() {
    if !dds_allowed("ctrl_c_to_the_process_group_leaves_a_finished_bag") {
        return;
    }
    let _serial = serial();
    let dir = scratch("script-ctrl-c");
    let out = dir.join("runs");
    // `env --default-signal=INT`: a deliverable SIGINT whatever the environment that runs the
    // suite ignores (a background job of a non-interactive shell starts with SIGINT ignored, which
    // bash cannot trap: the script would say so and Ctrl-C could not stop it).
    let mut cmd = Command::new("env");
    cmd.arg("--default-signal=INT")
        .arg(script("paper_sim.sh"))
        .args(["--duration", "600", "--out", out.to_str().unwrap()])
        .env("ROS_DOMAIN_ID", "88")
        // Its own process group, as a shell gives a foreground job: the terminal's Ctrl-C goes
        // to the whole group.
        .process_group(0)
        .stdin(Stdio::null())
        .stdout(std::fs::File::create(dir.join("paper_sim.out")).unwrap())
        .stderr(std::fs::File::create(dir.join("paper_sim.err")).unwrap());
    let child = cmd.spawn().unwrap();
    let mut p = Proc {
        name: "paper_sim".into(),
        pid: child.id(),
        child: Some(child),
        stdout_path: dir.join("paper_sim.out"),
        stderr_path: dir.join("paper_sim.err"),
    };
    wait_run_started(&p, &out);
    Command::new("kill")
        .args(["-s", "INT", "--", &format!("-{}", p.pid)])
        .status()
        .unwrap();
    let status = p.wait(Duration::from_secs(120));
    assert_eq!(status.code(), Some(130), "{}", p.stderr());
    let run = run_folder(&out);
    let bag = Bag::open(run.join("run.mcap")).unwrap();
    assert!(bag.is_complete(), "the bag has its summary");
    let rec = std::fs::read_to_string(run.join("logs/recorder.out")).unwrap();
    assert!(
        rec.contains("\"messages\":"),
        "the recorder finished: {rec}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Starts paper_sim.sh (stand-ins from `bin`, the host network) as `argv0 ARGS...`, e.g. under a
/// wrapper; waits for the three processes.
fn start_with_stand_ins(dir: &Path, bin: &Path, wrapper: &[&str]) -> Proc {
    let sh = script("paper_sim.sh");
    let mut argv: Vec<&str> = wrapper.to_vec();
    argv.extend([
        sh.to_str().unwrap(),
        "--host-network",
        "--out",
        dir.to_str().unwrap(),
    ]);
    let child = Command::new(argv[0])
        .args(&argv[1..])
        .env("RODR_BIN", bin)
        .env("ROS_DOMAIN_ID", "97")
        .stdin(Stdio::null())
        .stdout(std::fs::File::create(dir.join("paper_sim.out")).unwrap())
        .stderr(std::fs::File::create(dir.join("paper_sim.err")).unwrap())
        .spawn()
        .unwrap();
    let p = Proc {
        name: "paper_sim".into(),
        pid: child.id(),
        child: Some(child),
        stdout_path: dir.join("paper_sim.out"),
        stderr_path: dir.join("paper_sim.err"),
    };
    wait_for(
        Duration::from_secs(60),
        &[&p],
        "the three processes",
        || {
            ["rodr-bag", "rodr_controller", "arm_plant_sim"]
                .iter()
                .all(|n| pid_of(bin, n).is_some())
        },
    );
    p
}

fn stand_ins(dir: &Path) -> PathBuf {
    bin_dir(
        dir,
        &[
            ("rodr-bag", MATCHED_RECORDER),
            ("rodr_controller", SLEEPER),
            ("arm_plant_sim", SLEEPER),
        ],
    )
}

#[test]
fn a_sigkilled_launcher_takes_its_processes_with_it() {
    let dir = scratch("script-kill-9");
    let bin = stand_ins(&dir);
    let mut p = start_with_stand_ins(&dir, &bin, &["env"]);
    // SIGKILL: no trap runs. The children's parent-death signal stops them.
    p.kill();
    let names = ["rodr-bag", "rodr_controller", "arm_plant_sim"];
    let all_gone = wait_until(Duration::from_secs(30), || {
        names.iter().all(|n| gone(pid_of(&bin, n).unwrap()))
    });
    let left: Vec<&str> = names
        .iter()
        .copied()
        .filter(|n| !gone(pid_of(&bin, n).unwrap()))
        .collect();
    assert!(
        all_gone,
        "left running after the launcher's SIGKILL: {left:?}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_launcher_started_with_sigint_ignored_says_so_and_stops_on_sigterm() {
    let dir = scratch("script-sigint-ignored");
    let bin = stand_ins(&dir);
    // As a background job of a non-interactive shell starts it: SIGINT ignored, which bash can
    // then not trap.
    let mut p = start_with_stand_ins(&dir, &bin, &["bash", "-c", "trap '' INT; exec \"$@\"", "-"]);
    assert!(
        p.stderr().contains("started with SIGINT ignored"),
        "{}",
        p.stderr()
    );
    Command::new("kill")
        .args(["-TERM", &p.pid.to_string()])
        .status()
        .unwrap();
    assert_eq!(
        p.wait(Duration::from_secs(60)).code(),
        Some(143),
        "{}",
        p.stderr()
    );
    for n in ["rodr-bag", "rodr_controller", "arm_plant_sim"] {
        assert!(gone(pid_of(&bin, n).unwrap()), "{n} left running");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_sigkilled_run_leaves_a_finished_bag_and_no_node() {
    if !dds_allowed("a_sigkilled_run_leaves_a_finished_bag_and_no_node") {
        return;
    }
    let _serial = serial();
    let dir = scratch("script-kill-9-run");
    let out = dir.join("runs");
    let domain = 157;
    let mut p = Proc::spawn(
        "paper_sim",
        &script("paper_sim.sh"),
        &["--duration", "600", "--out", out.to_str().unwrap()],
        domain,
        &dir,
    );
    wait_run_started(&p, &out);
    std::thread::sleep(Duration::from_secs(2));
    p.kill();
    // Each node got one SIGTERM as the launcher died: the recorder finishes the bag and exits.
    let none_left = wait_until(Duration::from_secs(60), || {
        processes_in_domain(domain).is_empty()
    });
    assert!(none_left, "left running: {:?}", processes_in_domain(domain));
    let run = run_folder(&out);
    let bag = Bag::open(run.join("run.mcap")).unwrap();
    assert!(bag.is_complete(), "the bag has its summary");
    assert!(
        bag.message_count() > 1_000,
        "{} messages",
        bag.message_count()
    );
    let _ = std::fs::remove_dir_all(&dir);
}
