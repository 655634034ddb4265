//! SROS2 security end to end (issue 9, items 4-5): the node pair and the recorder as separate
//! processes with enclaves of a `make_keystore.sh` keystore, `ROS_SECURITY_STRATEGY=Enforce`,
//! inside the loopback-only network namespace.
//!
//! - A secured lockstep run applies the offline runner's commands bit for bit (so it is the
//!   unsecured pair's run, which e2e_lockstep checks the same way), while an unsecured
//!   participant on the same domain publishes full-scale `/motor_voltages` all along and reads:
//!   it gets no sample of the secured topics, and none of its commands reaches the plant. The
//!   secured recorder's bag holds every state, command and reference of the run.
//! - Bad keystores exit 2 naming the file, before any DDS entity: a plain participant listening
//!   on the domain discovers none of them (and does discover a good secured node afterwards). A
//!   grant for other domains, which only RustDDS checks, exits 2 with RustDDS's message.
#![allow(clippy::unwrap_used)]

mod support;

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use bags::Bag;
use msgs::{Float64MultiArray, JointState};
use rodr_controller::offline;
use rodr_ros::{context_with, ros_args, DdsConfig, DiscoveryRange, NodeSpec, RosNode};
use rustdds::dds::statusevents::{DomainParticipantStatusEvent, StatusEvented};
use rustdds::RTPSEntity;
use support::*;

/// A keystore from launch_scripts/make_keystore.sh in `dir/name`.
fn keystore(dir: &Path, name: &str) -> PathBuf {
    let ks = dir.join(name);
    let out = std::process::Command::new("bash")
        .arg(root().join("launch_scripts/make_keystore.sh"))
        .arg(&ks)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    ks
}

/// `ROS_SECURITY_*` for `ks`, Enforce.
fn enforce(ks: &Path) -> Vec<(&'static str, String)> {
    vec![
        ("ROS_SECURITY_ENABLE", "true".into()),
        ("ROS_SECURITY_STRATEGY", "Enforce".into()),
        ("ROS_SECURITY_KEYSTORE", ks.display().to_string()),
    ]
}

fn env_refs<'a>(env: &'a [(&'static str, String)]) -> Vec<(&'static str, &'a str)> {
    env.iter().map(|(k, v)| (*k, v.as_str())).collect()
}

/// Where a process runs: its domain, scratch folder and environment.
struct At<'a> {
    domain: u32,
    dir: &'a Path,
    env: &'a [(&'static str, String)],
}

/// `program` (a workspace binary, or rodr-bag with `pre` before `--ros-args`) with the enclave
/// `/rodr/<enclave>`, `params` as `-p`, and `env`.
fn secured(
    name: &str,
    program: &Path,
    pre: &[&str],
    enclave: &str,
    params: &[&str],
    at: &At,
) -> Proc {
    let enclave = format!("/rodr/{enclave}");
    let mut args: Vec<&str> = pre.to_vec();
    args.extend(["--ros-args", "--enclave", &enclave]);
    for p in params {
        args.extend(["-p", p]);
    }
    Proc::spawn_env(name, program, &args, at.domain, at.dir, &env_refs(at.env))
}

/// A plain (unsecured) RustDDS participant on `domain`, loopback only, that counts the
/// participants it discovers.
struct Listener {
    dp: rustdds::DomainParticipant,
    seen: Vec<rustdds::GUID>,
}

impl Listener {
    fn new(domain: u16) -> Listener {
        let cfg = DdsConfig {
            domain_id: domain,
            range: DiscoveryRange::Localhost,
            warnings: vec![],
        };
        Listener {
            dp: cfg.participant_builder().build().unwrap(),
            seen: Vec::new(),
        }
    }

    /// The other participants discovered so far.
    fn discovered(&mut self) -> usize {
        let own = self.dp.guid().prefix;
        while let Some(ev) = self.dp.status_listener().try_recv_status() {
            if let DomainParticipantStatusEvent::ParticipantDiscovered { dpd } = ev {
                if dpd.guid.prefix != own && !self.seen.contains(&dpd.guid) {
                    self.seen.push(dpd.guid);
                }
            }
        }
        self.seen.len()
    }
}

/// `k,v0,v1` lines of a plant's command log.
fn command_log(path: &Path) -> Vec<(u64, f64, f64)> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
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

#[test]
fn a_secured_lockstep_run_is_the_offline_run_and_an_uncredentialed_participant_neither_reads_nor_commands(
) {
    if !dds_allowed("a_secured_lockstep_run_is_the_offline_run_and_an_uncredentialed_participant_neither_reads_nor_commands") {
        return;
    }
    let dir = scratch("secured-lockstep");
    let domain: u16 = 171;
    let ks = keystore(&dir, "keystore");
    let env = enforce(&ks);
    let duration_s = 3.0;

    // The intruder: an ordinary ros2-client node on the domain, reading the secured topics and
    // publishing full-scale commands every millisecond from before the run to its end.
    let ctx = context_with(&DdsConfig {
        domain_id: domain,
        range: DiscoveryRange::Localhost,
        warnings: vec![],
    })
    .unwrap();
    let args = ros_args::parse(&[], "intruder").unwrap();
    let mut node = RosNode::new(&ctx, NodeSpec::new("intruder"), &args).unwrap();
    let states = node
        .subscription::<JointState>("/joint_states", &rodr_ros::qos::joint_states_qos())
        .unwrap();
    let commands = node
        .subscription::<Float64MultiArray>("/motor_voltages", &rodr_ros::qos::motor_voltages_qos())
        .unwrap();
    let forged = node
        .publisher::<Float64MultiArray>("/motor_voltages", &rodr_ros::qos::motor_voltages_qos())
        .unwrap();
    let stop = Arc::new(AtomicBool::new(false));
    let counter = || Arc::new(AtomicU64::new(0));
    let (read, sent, own) = (counter(), counter(), counter());
    let intruder = {
        let (stop, read, sent, own) = (stop.clone(), read.clone(), sent.clone(), own.clone());
        std::thread::spawn(move || {
            while !stop.load(Ordering::Relaxed) {
                while let Ok(Some(_)) = states.take() {
                    read.fetch_add(1, Ordering::Relaxed);
                }
                // Its own forged commands come back (its reader works); anything else would be
                // the secured controller's.
                while let Ok(Some((m, _))) = commands.take() {
                    if m.data == [40.0, -40.0] {
                        own.fetch_add(1, Ordering::Relaxed);
                    } else {
                        read.fetch_add(1, Ordering::Relaxed);
                    }
                }
                if forged
                    .publish(Float64MultiArray::motor_voltages(&[40.0, -40.0]))
                    .is_ok()
                {
                    sent.fetch_add(1, Ordering::Relaxed);
                }
                std::thread::sleep(Duration::from_millis(1));
            }
            (states, commands, forged)
        })
    };
    let mut listener = Listener::new(domain);

    let bag = dir.join("run.mcap");
    let d = u32::from(domain);
    let at = At {
        domain: d,
        dir: &dir,
        env: &env,
    };
    let mut rec = secured(
        "recorder",
        &rodr_bag(),
        &[
            "--quiet",
            "record",
            "-o",
            bag.to_str().unwrap(),
            "--scenario",
            "paper-sim1",
        ],
        "rodr_bag",
        &[],
        &at,
    );
    wait_for(Duration::from_secs(60), &[&rec], "the recorder", || {
        rec.stderr().contains("recording /")
    });
    let mut ctl = secured(
        "controller",
        &bin("rodr_controller"),
        &[],
        "rodr_controller",
        &["use_sim_time:=true"],
        &at,
    );
    let log = dir.join("commands.csv");
    let log_param = format!("command_log_path:={}", log.display());
    let duration_param = format!("duration_s:={duration_s:?}");
    let mut plant = secured(
        "plant",
        &bin("arm_plant_sim"),
        &[],
        "arm_plant_sim",
        &[
            "use_sim_time:=true",
            &duration_param,
            &log_param,
            "wait_for_readers:=2",
        ],
        &at,
    );
    let status = plant.wait_watching(Duration::from_secs(300), &[&ctl, &rec]);
    assert!(status.success(), "plant: {}", plant.stderr());
    let p = plant.last_json();
    stop_all(&mut [&mut ctl]);
    std::thread::sleep(Duration::from_millis(300));
    stop_all(&mut [&mut rec]);
    stop.store(true, Ordering::Relaxed);
    let _endpoints = intruder.join().unwrap();
    let c = ctl.last_json();
    let r = rec.last_json();
    eprintln!(
        "plant: {p}\ncontroller: {c}\nrecorder: {r}\nintruder: {} forged commands sent, {} \
         read back, {} secured samples read",
        sent.load(Ordering::Relaxed),
        own.load(Ordering::Relaxed),
        read.load(Ordering::Relaxed)
    );
    for (who, proc) in [("controller", &ctl), ("plant", &plant), ("recorder", &rec)] {
        assert!(
            proc.stderr().contains("security: enclave /rodr/"),
            "{who} did not load its enclave: {}",
            proc.stderr()
        );
    }

    // The run is the offline run, one command per sample, bit for bit: nothing forged got in.
    let scenario = offline::scenario("paper-sim1")
        .unwrap()
        .with_duration(duration_s);
    let mut expected = Vec::new();
    offline::run(&scenario, |s| {
        expected.push((s.k, s.voltage_v[0], s.voltage_v[1]))
    })
    .unwrap();
    let applied = command_log(&log);
    assert_eq!(applied.len(), expected.len(), "one command per sample");
    for (got, want) in applied.iter().zip(&expected) {
        assert!(
            got.0 == want.0
                && got.1.to_bits() == want.1.to_bits()
                && got.2.to_bits() == want.2.to_bits(),
            "sample {}: applied {got:?}, offline {want:?}",
            want.0
        );
    }
    assert_eq!(p["samples"], 3000, "{p}");
    assert_eq!(c["answered"], 3000, "{c}");

    // The intruder was there all along (it published, and saw the secured participants' plain
    // SPDP announcements), yet read nothing of theirs.
    assert!(
        sent.load(Ordering::Relaxed) > 1000,
        "the intruder barely ran"
    );
    assert!(
        own.load(Ordering::Relaxed) > 0,
        "the intruder's reader never got even its own commands"
    );
    assert!(
        listener.discovered() >= 3,
        "the listener discovered {} participants: was it on the domain?",
        listener.discovered()
    );
    assert_eq!(
        read.load(Ordering::Relaxed),
        0,
        "the intruder read secured data"
    );

    // The secured recorder's bag: every state, reference and command of the run, the commands
    // the offline ones (the controller's 0 V on leaving may follow).
    assert_eq!(r["lost"], serde_json::json!({}), "{r}");
    for t in ["/joint_states", "/rodr_controller/reference"] {
        assert_eq!(r["topics"][t], 3000, "{t}: {r}");
    }
    let b = Bag::open(&bag).unwrap();
    let recorded: Vec<[f64; 2]> = b
        .read_topic::<Float64MultiArray>("/motor_voltages")
        .unwrap()
        .into_iter()
        .map(|(_, m)| [m.data[0], m.data[1]])
        .collect();
    assert!(recorded.len() == 3000 || recorded.len() == 3001, "{r}");
    for (i, (v, want)) in recorded.iter().zip(&expected).enumerate() {
        assert!(
            v[0].to_bits() == want.1.to_bits() && v[1].to_bits() == want.2.to_bits(),
            "recorded command {i}: {v:?} vs offline {want:?}"
        );
    }
    node.shutdown();
}

fn stop_all(procs: &mut [&mut Proc]) {
    for p in procs.iter_mut() {
        let s = p.interrupt(Duration::from_secs(30));
        assert!(s.success(), "{} exited with {s:?}: {}", p.name, p.stderr());
    }
}

/// Runs the controller with enclave `/rodr/<enclave>` and `env`; it must exit 2 within 10 s
/// with `needles` in its error. Returns the time it took.
fn refused(
    name: &str,
    enclave: &str,
    env: &[(&'static str, String)],
    needles: &[&str],
    domain: u32,
    dir: &Path,
) -> Duration {
    let t0 = Instant::now();
    let mut p = secured(
        name,
        &bin("rodr_controller"),
        &[],
        enclave,
        &["use_sim_time:=true"],
        &At { domain, dir, env },
    );
    let s = p.wait(Duration::from_secs(10));
    let took = t0.elapsed();
    let err = p.stderr();
    assert_eq!(s.code(), Some(2), "{name}: {s:?}\n{err}");
    for n in needles {
        assert!(err.contains(n), "{name}: no {n:?} in\n{err}");
    }
    assert!(
        !err.contains("controller up"),
        "{name}: the node started:\n{err}"
    );
    took
}

#[test]
fn bad_keystores_exit_2_naming_the_file_before_any_dds_entity() {
    if !dds_allowed("bad_keystores_exit_2_naming_the_file_before_any_dds_entity") {
        return;
    }
    let dir = scratch("secured-refusals");
    let domain: u16 = 172;
    let d = u32::from(domain);
    let mut listener = Listener::new(domain);
    let ks = keystore(&dir, "keystore");
    let other = keystore(&dir, "other");
    let env = enforce(&ks);
    let at = At {
        domain: d,
        dir: &dir,
        env: &env,
    };
    let enclave = |ks: &Path, node: &str| ks.join("enclaves/rodr").join(node);
    let ctl_dir = enclave(&ks, "rodr_controller");
    let mut took = Vec::new();

    // A missing file.
    let key = std::fs::read(ctl_dir.join("key.pem")).unwrap();
    std::fs::remove_file(ctl_dir.join("key.pem")).unwrap();
    took.push(refused(
        "missing-key",
        "rodr_controller",
        &env,
        &["key.pem", "cannot read"],
        d,
        &dir,
    ));
    std::fs::write(ctl_dir.join("key.pem"), &key).unwrap();
    // Garbage where a certificate should be.
    let cert = std::fs::read(ctl_dir.join("cert.pem")).unwrap();
    std::fs::write(
        ctl_dir.join("cert.pem"),
        "-----BEGIN CERTIFICATE-----\nbm90IGEgY2VydA==\n-----END CERTIFICATE-----\n",
    )
    .unwrap();
    took.push(refused(
        "garbage-cert",
        "rodr_controller",
        &env,
        &["cert.pem", "not a PEM X.509 certificate"],
        d,
        &dir,
    ));
    // An identity (and its key) from another keystore's CA.
    for f in ["cert.pem", "key.pem"] {
        std::fs::copy(enclave(&other, "rodr_controller").join(f), ctl_dir.join(f)).unwrap();
    }
    took.push(refused(
        "foreign-identity",
        "rodr_controller",
        &env,
        &["cert.pem", "not signed by the identity CA"],
        d,
        &dir,
    ));
    std::fs::write(ctl_dir.join("cert.pem"), &cert).unwrap();
    std::fs::write(ctl_dir.join("key.pem"), &key).unwrap();
    // Permissions of another enclave (signed by the right CA).
    let perms = std::fs::read(ctl_dir.join("permissions.p7s")).unwrap();
    std::fs::copy(
        enclave(&ks, "arm_plant_sim").join("permissions.p7s"),
        ctl_dir.join("permissions.p7s"),
    )
    .unwrap();
    took.push(refused(
        "other-permissions",
        "rodr_controller",
        &env,
        &["permissions.p7s", "no grant", "CN=/rodr/rodr_controller"],
        d,
        &dir,
    ));
    std::fs::write(ctl_dir.join("permissions.p7s"), &perms).unwrap();
    // Permissions, validly signed, whose grant stops at domain 5: what only RustDDS checks; its
    // refusal exits 2 with its message.
    let xml = std::fs::read_to_string(ctl_dir.join("permissions.xml")).unwrap();
    let narrow = dir.join("narrow.xml");
    std::fs::write(&narrow, xml.replace("<max>232</max>", "<max>5</max>")).unwrap();
    let signed = std::process::Command::new("openssl")
        .args(["smime", "-sign", "-text", "-md", "sha256", "-in"])
        .arg(&narrow)
        .arg("-out")
        .arg(ctl_dir.join("permissions.p7s"))
        .arg("-signer")
        .arg(ks.join("public/permissions_ca.cert.pem"))
        .arg("-inkey")
        .arg(ks.join("private/permissions_ca.key.pem"))
        .status()
        .unwrap();
    assert!(signed.success());
    took.push(refused(
        "outside-the-grant",
        "rodr_controller",
        &env,
        &[
            "RustDDS refused the enclave",
            "Access control does not allow",
        ],
        d,
        &dir,
    ));
    std::fs::write(ctl_dir.join("permissions.p7s"), &perms).unwrap();
    // An enclave the keystore does not have, with Enforce.
    took.push(refused(
        "no-enclave",
        "nobody",
        &env,
        &["Enforce", "enclaves/rodr/nobody"],
        d,
        &dir,
    ));
    // The recorder too, and it leaves no bag behind.
    let bag = dir.join("never.mcap");
    std::fs::remove_file(enclave(&ks, "rodr_bag").join("governance.p7s")).unwrap();
    let mut rec = secured(
        "recorder",
        &rodr_bag(),
        &["--quiet", "record", "-o", bag.to_str().unwrap()],
        "rodr_bag",
        &[],
        &at,
    );
    let s = rec.wait(Duration::from_secs(10));
    assert_eq!(s.code(), Some(2), "{}", rec.stderr());
    assert!(rec.stderr().contains("governance.p7s"), "{}", rec.stderr());
    assert!(!bag.exists(), "the refused recorder wrote a bag");
    eprintln!("refusals took {took:?}");
    assert!(took.iter().all(|t| *t < Duration::from_secs(5)), "{took:?}");

    // None of them ever announced a participant.
    std::thread::sleep(Duration::from_secs(2));
    assert_eq!(listener.discovered(), 0, "a refused node joined the domain");

    // The listener does see nodes: a permissive node without an enclave runs unsecured with a
    // warning, and a good secured one announces itself too.
    let mut permissive_env = env.clone();
    permissive_env[1].1 = "Permissive".into();
    let mut loose = secured(
        "permissive",
        &bin("rodr_controller"),
        &[],
        "nobody",
        &["use_sim_time:=true"],
        &At {
            env: &permissive_env,
            ..at
        },
    );
    let mut good = secured(
        "good",
        &bin("rodr_controller"),
        &[],
        "rodr_controller",
        &["use_sim_time:=true"],
        &at,
    );
    wait_for(
        Duration::from_secs(60),
        &[&loose, &good],
        "the listener to discover both nodes",
        || listener.discovered() >= 2,
    );
    assert!(
        loose.stderr().contains("running WITHOUT security"),
        "{}",
        loose.stderr()
    );
    assert!(
        good.stderr()
            .contains("security: enclave /rodr/rodr_controller"),
        "{}",
        good.stderr()
    );
    stop_all(&mut [&mut loose, &mut good]);
}
