//! A secured non-Rust DDS peer and the secured nodes: `interop/secure_peer`, on
//! eProsima Fast DDS 2.9 (Debian's `libfastrtps-dev`, with its builtin DDS Security plugins), loads
//! enclaves of a `make_keystore.sh --peer secure_peer` keystore as rcl does, with
//! `ROS_SECURITY_STRATEGY=Enforce`, inside the loopback-only network namespace.
//!
//! - With its own subscribe-only enclave it reads the secured lockstep pair (the plant starts only
//!   once the peer's reader is matched): the joint states in order, stamped k·σ, and the commands
//!   bit for bit the offline runner's, in order. It is not in the loop (the pair runs at full speed,
//!   keep last 10), and on this loaded 2-core machine it missed bursts of up to 126 samples in 2 of
//!   7 runs by hand (2,711 and 2,928 of 3,000; the others all): so at least half is required.
//! - With the plant's enclave it is the lockstep plant: the secured controller answers each of its
//!   joint states.
//! - Its subscribe-only enclave may not publish `/joint_states` (Fast DDS's access control refuses
//!   the writer), and Enforce without the enclave's folder exits 2.
//!
//! The peer is built on first use into `target/<profile>/secure_peer/` by
//! `interop/secure_peer/build.sh`. Cyclone DDS 0.10 does not complete a handshake with RustDDS
//! 0.15.1 (interop/README.md, "secure_peer"), so it is not tested here.
#![allow(clippy::unwrap_used)]

use test_support::bag_tools as support;

use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

use support::security::*;
use support::*;

/// The peer's own enclave (`make_keystore.sh --peer`).
const PEER: &str = "secure_peer";

/// A keystore from launch_scripts/make_keystore.sh with the peer's enclave, in `dir/name`.
fn peer_keystore(dir: &Path, name: &str) -> PathBuf {
    let ks = keystore(dir, name, &["--peer", PEER]);
    assert!(ks
        .join("enclaves/rodr")
        .join(PEER)
        .join("permissions.p7s")
        .exists());
    ks
}

/// The built peer, or None when its Debian packages are missing (then the test is skipped, or
/// fails under `RODR_DDS_TESTS=required`: .ci/install_deps.sh installs them). Built once per
/// test binary; build.sh does nothing when the binary is up to date.
fn secure_peer(test: &str) -> Option<PathBuf> {
    static BUILT: OnceLock<Result<PathBuf, (Option<i32>, String)>> = OnceLock::new();
    let built = BUILT.get_or_init(|| {
        // target/<profile>/deps/<test> -> target/<profile>/secure_peer
        let exe = std::env::current_exe().unwrap();
        let out_dir = exe.parent().unwrap().parent().unwrap().join("secure_peer");
        let out = std::process::Command::new("bash")
            .arg(root().join("interop/secure_peer/build.sh"))
            .arg(&out_dir)
            .output()
            .unwrap();
        let stdout = String::from_utf8_lossy(&out.stdout);
        match stdout.lines().last() {
            Some(path) if out.status.success() => Ok(PathBuf::from(path.trim())),
            _ => Err((
                out.status.code(),
                String::from_utf8_lossy(&out.stderr).into_owned(),
            )),
        }
    });
    match built {
        Ok(p) => Some(p.clone()),
        Err((Some(3), why)) if std::env::var("RODR_DDS_TESTS").as_deref() != Ok("required") => {
            eprintln!("SKIP {test}: {why}");
            None
        }
        Err((code, why)) => panic!("{test}: interop/secure_peer/build.sh exited {code:?}:\n{why}"),
    }
}

/// The peer with `args` (its options and mode).
fn peer(name: &str, program: &Path, args: &[&str], at: &At) -> Proc {
    Proc::spawn_env(name, program, args, at.domain, at.dir, &env_refs(at.env))
}

fn stop(p: &mut Proc) {
    stop_all(&mut [p]);
}

/// A test's start: the built peer, this binary's serial lock, a scratch folder and a keystore
/// with the peer's enclave, Enforce. None: skip (no DDS tests, or no peer).
struct Setup {
    program: PathBuf,
    dir: PathBuf,
    env: Vec<(&'static str, String)>,
    domain: u32,
    _serial: std::sync::MutexGuard<'static, ()>,
}

impl Setup {
    fn new(test: &str, scratch_name: &str, domain: u32) -> Option<Setup> {
        if !dds_allowed(test) {
            return None;
        }
        let program = secure_peer(test)?;
        let serial = serial();
        let dir = scratch(scratch_name);
        let ks = peer_keystore(&dir, "keystore");
        Some(Setup {
            program,
            env: enforce(&ks),
            dir,
            domain,
            _serial: serial,
        })
    }

    fn at(&self) -> At<'_> {
        At {
            domain: self.domain,
            dir: &self.dir,
            env: &self.env,
        }
    }
}

#[test]
fn a_secured_fast_dds_peer_reads_the_secured_lockstep_pair_bit_for_bit() {
    let Some(setup) = Setup::new(
        "a_secured_fast_dds_peer_reads_the_secured_lockstep_pair_bit_for_bit",
        "secured-peer-echo",
        173,
    ) else {
        return;
    };
    let (program, dir, at) = (&setup.program, &setup.dir, setup.at());
    let n = 3000; // 3 s of lockstep at σ = 1 ms

    let t0 = Instant::now();
    let enclave = format!("/rodr/{PEER}");
    let mut echo = peer(
        "peer-echo",
        program,
        &[
            "--enclave",
            &enclave,
            "--count",
            &n.to_string(),
            "--wait",
            "120",
            "--timeout",
            "120",
            "--idle",
            "5",
            "--print",
            "echo",
            "/joint_states:JointState",
            "/motor_voltages:Float64MultiArray",
        ],
        &at,
    );
    wait_for(
        Duration::from_secs(30),
        &[&echo],
        "the peer's readers",
        || echo.stderr().contains("secure_peer: listening"),
    );
    let mut ctl = secured_node(
        "controller",
        "rodr_controller",
        "rodr_controller",
        &["use_sim_time:=true"],
        &at,
    );
    // One participant's start at a time: the controller's endpoints exist before the plant's
    // participant appears (fewer discovery events at once; RustDDS 0.15.1 can deadlock while
    // creating an endpoint under a burst of them, DESIGN.md).
    wait_for(
        Duration::from_secs(60),
        &[&ctl, &echo],
        "the controller",
        || ctl.stderr().contains("controller up"),
    );
    // The peer's command reader and the controller's writer have their own handshake: done
    // before sample 0, or the peer misses the commands (a CI rehearsal: matched 0.8 s after the
    // 3 s run ended).
    wait_for(
        Duration::from_secs(60),
        &[&ctl, &echo],
        "the peer's /motor_voltages reader to match the controller",
        || echo.stderr().contains("rt/motor_voltages matched a writer"),
    );
    // Two /joint_states readers before sample 0: the controller's and the peer's, so the plant
    // starts once the peer's handshake and matching are done.
    let log = dir.join("commands.csv");
    let log_param = format!("command_log_path:={}", log.display());
    let mut plant = secured_node(
        "plant",
        "arm_plant_sim",
        "arm_plant_sim",
        &[
            "use_sim_time:=true",
            "duration_s:=3.0",
            &log_param,
            "wait_for_readers:=2",
        ],
        &at,
    );
    let status = plant.wait_watching(Duration::from_secs(300), &[&ctl]);
    assert!(status.success(), "plant: {}", plant.stderr());
    let s = echo.wait(Duration::from_secs(120));
    assert!(
        s.success(),
        "peer: {s:?}\n{}\n{}",
        echo.stderr(),
        echo.stdout().lines().last().unwrap_or("")
    );
    stop(&mut ctl);
    let took = t0.elapsed();
    let e = echo.last_json();
    let p = plant.last_json();
    let c = ctl.last_json();
    eprintln!("peer: {e}\nplant: {p}\ncontroller: {c}\nwhole run: {took:?}");
    assert_enclave_loaded(&[&echo, &ctl, &plant]);
    assert_eq!(e["secured"], true, "{e}");
    assert_eq!(p["samples"], n, "{p}");
    assert_eq!(c["answered"], n, "{c}");
    for t in ["rt/joint_states", "rt/motor_voltages"] {
        let got = e["topics"][t]["samples"].as_u64().unwrap();
        assert!(got >= n as u64 / 2, "{t}: {got} of {n} samples: {e}");
    }

    // What the peer printed: states stamped k·σ in order, and commands that are the offline
    // runner's (so also what the plant applied), bit for bit and in order.
    let lines = json_lines(&echo.stdout());
    let states: Vec<i64> = lines
        .iter()
        .filter(|l| l["_topic"] == "rt/joint_states")
        .map(|l| {
            let st = &l["header"]["stamp"];
            st["sec"].as_i64().unwrap() * 1_000_000_000 + st["nanosec"].as_i64().unwrap()
        })
        .collect();
    assert_eq!(
        states.len() as u64,
        e["topics"]["rt/joint_states"]["samples"].as_u64().unwrap(),
        "states printed"
    );
    for (i, stamp) in states.iter().enumerate() {
        assert!(
            stamp % 1_000_000 == 0 && (0..n as i64 * 1_000_000).contains(stamp),
            "state {i}: stamp {stamp} ns is not a sample of the run"
        );
        assert!(
            i == 0 || *stamp >= states[i - 1],
            "state {i}: stamp {stamp} ns after {} ns",
            states[i - 1]
        );
    }
    // A stamp read twice is a state the plant sent again after its resend timeout.
    let repeated_states = states.windows(2).filter(|w| w[0] == w[1]).count() as u64;
    let plant_resends = p["resends"].as_u64().unwrap();
    assert!(
        repeated_states <= plant_resends,
        "{repeated_states} states read twice: {p}"
    );
    let commands: Vec<(f64, f64)> = lines
        .iter()
        .filter(|l| l["_topic"] == "rt/motor_voltages")
        .map(|l| {
            let d = l["data"].as_array().unwrap();
            assert_eq!(d.len(), 2, "{l}");
            (d[0].as_f64().unwrap(), d[1].as_f64().unwrap())
        })
        .collect();
    let expected: Vec<(f64, f64)> = offline_commands(3.0)
        .into_iter()
        .map(|(_, v1, v2)| (v1, v2))
        .collect();
    assert_eq!(expected.len(), n);
    assert_eq!(
        commands.len() as u64,
        e["topics"]["rt/motor_voltages"]["samples"]
            .as_u64()
            .unwrap(),
        "commands printed"
    );
    let same = |a: &(f64, f64), b: &(f64, f64)| {
        a.0.to_bits() == b.0.to_bits() && a.1.to_bits() == b.1.to_bits()
    };
    // Each command read is an offline one, later than the one before it, or a repeat of the one
    // before it (the controller's answer to a state sent again).
    let ctl_resent = c["resent"].as_u64().unwrap();
    let (mut next, mut repeats) = (0, 0);
    for (i, got) in commands.iter().enumerate() {
        if next > 0 && same(got, &expected[next - 1]) && i > 0 && same(got, &commands[i - 1]) {
            repeats += 1;
            continue;
        }
        let Some(k) = expected[next..].iter().position(|want| same(got, want)) else {
            panic!(
                "command {i}: the peer read {got:?}, not an offline command after sample {next}"
            );
        };
        next += k + 1;
    }
    assert!(repeats <= ctl_resent, "{repeats} commands read twice: {c}");
    eprintln!(
        "peer read {} of {n} states and {} of {n} commands",
        states.len(),
        commands.len()
    );
}

#[test]
fn a_secured_fast_dds_plant_is_answered_by_the_secured_controller() {
    let Some(setup) = Setup::new(
        "a_secured_fast_dds_plant_is_answered_by_the_secured_controller",
        "secured-peer-plant",
        174,
    ) else {
        return;
    };
    let (program, at) = (&setup.program, setup.at());
    let n = 2000;
    let mut ctl = secured_node(
        "controller",
        "rodr_controller",
        "rodr_controller",
        &["use_sim_time:=true"],
        &at,
    );
    // The peer waits for the controller's reader and writer (the handshake), then sends sample
    // k once sample k-1 is answered.
    let mut fake = peer(
        "peer-plant",
        program,
        &[
            "--enclave",
            "/rodr/arm_plant_sim",
            "--count",
            &n.to_string(),
            "--wait",
            "120",
            "--timeout",
            "120",
            "--print",
            "plant",
        ],
        &at,
    );
    let s = fake.wait_watching(Duration::from_secs(300), &[&ctl]);
    assert!(s.success(), "peer: {s:?}\n{}", fake.stderr());
    stop(&mut ctl);
    let f = fake.last_json();
    let c = ctl.last_json();
    eprintln!("peer plant: {f}\ncontroller: {c}");
    assert_enclave_loaded(&[&fake, &ctl]);
    assert_eq!(f["secured"], true, "{f}");
    assert_eq!(f["answered"], n, "{f}");
    assert_eq!(c["answered"], n, "{c}");
    assert_eq!(c["refused"], 0, "{c}");
    // Every answer is a command of two finite voltages within the controller's ±40 V.
    let answers: Vec<serde_json::Value> = json_lines(&fake.stdout())
        .into_iter()
        .filter(|l| l["_topic"] == "rt/motor_voltages")
        .collect();
    assert!(answers.len() >= n, "{} answers printed", answers.len());
    for a in &answers {
        let d = a["data"].as_array().unwrap();
        assert_eq!(d.len(), 2, "{a}");
        for v in d {
            let v = v.as_f64().unwrap_or(f64::NAN);
            assert!(v.is_finite() && v.abs() <= 40.0, "{a}");
        }
    }
}

#[test]
fn the_peers_subscribe_only_enclave_may_not_publish_and_enforce_needs_the_folder() {
    let Some(setup) = Setup::new(
        "the_peers_subscribe_only_enclave_may_not_publish_and_enforce_needs_the_folder",
        "secured-peer-refusals",
        175,
    ) else {
        return;
    };
    let (program, at) = (&setup.program, setup.at());
    let enclave = format!("/rodr/{PEER}");
    let mut forger = peer(
        "peer-forger",
        program,
        &[
            "--enclave",
            &enclave,
            "--count",
            "1",
            "--wait",
            "5",
            "plant",
        ],
        &at,
    );
    let s = forger.wait(Duration::from_secs(30));
    assert_eq!(s.code(), Some(2), "{}", forger.stderr());
    assert!(
        forger
            .stderr()
            .contains("cannot create a writer of rt/joint_states"),
        "{}",
        forger.stderr()
    );
    let mut lost = peer(
        "peer-no-enclave",
        program,
        &[
            "--enclave",
            "/rodr/nobody",
            "echo",
            "/joint_states:JointState",
        ],
        &at,
    );
    let s = lost.wait(Duration::from_secs(30));
    assert_eq!(s.code(), Some(2), "{}", lost.stderr());
    assert!(
        lost.stderr().contains("no folder") && lost.stderr().contains("/rodr/nobody"),
        "{}",
        lost.stderr()
    );
}
