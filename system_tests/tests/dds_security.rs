//! SROS2 security end to end: the node pair and the recorder as separate
//! processes with enclaves of a `make_keystore.sh` keystore, `ROS_SECURITY_STRATEGY=Enforce`,
//! inside the loopback-only network namespace.
//!
//! - A secured lockstep run applies the offline runner's commands bit for bit (so it is the
//!   unsecured pair's run, which e2e_lockstep checks the same way), while an unsecured
//!   participant on the same domain publishes full-scale `/motor_voltages` all along and reads:
//!   it gets no sample of the secured topics, and none of its commands reaches the plant. Two
//!   authenticated intruders run beside it: the recorder's enclave, allowed to read but not to
//!   publish `/motor_voltages`, gets no publisher (and reads the controller's commands); the
//!   recorder's identity with forged permissions (granting everything, signed by another
//!   keystore's permissions CA) publishes, and the secured nodes neither hear it nor send it
//!   anything. The secured recorder's bag holds every state, command and reference of the run.
//! - Bad keystores exit 2 naming the file, before any DDS entity: a plain participant listening
//!   on the domain discovers none of them (and does discover a good secured node afterwards). A
//!   grant for other domains, which only RustDDS checks, exits 2 with RustDDS's message.
#![allow(clippy::unwrap_used)]

use test_support::bag_tools as support;

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use bags::Bag;
use msgs::{Float64MultiArray, JointState};
use rodr_ros::security::{SecurityConfig, Strategy};
use rodr_ros::{context_secured, ros_args, DdsConfig, DiscoveryRange, NodeSpec, RosNode};
use ros2_client::{Context, Publisher, Subscription};
use rustdds::dds::statusevents::{DomainParticipantStatusEvent, StatusEvented};
use rustdds::RTPSEntity;
use support::security::*;
use support::*;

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

/// What an intruder did: commands sent, its own commands read back, other samples read.
#[derive(Debug, Default, Clone, Copy)]
struct Counts {
    sent: u64,
    own: u64,
    read: u64,
}

/// A node's endpoints on their own thread until stopped: it reads what its subscriptions get
/// and, with a publisher, publishes full-scale commands every millisecond.
struct Intruder {
    stop: Arc<AtomicBool>,
    thread: std::thread::JoinHandle<Counts>,
}

/// The forged commands.
const FORGED_V: [f64; 2] = [40.0, -40.0];

impl Intruder {
    fn start(
        states: Option<Subscription<JointState>>,
        commands: Subscription<Float64MultiArray>,
        forged: Option<Publisher<Float64MultiArray>>,
    ) -> Intruder {
        let stop = Arc::new(AtomicBool::new(false));
        let flag = stop.clone();
        let thread = std::thread::spawn(move || {
            let mut n = Counts::default();
            while !flag.load(Ordering::Relaxed) {
                while let Some(Ok(Some(_))) = states.as_ref().map(|s| s.take()) {
                    n.read += 1;
                }
                // Its own forged commands come back (where its reader works); anything else
                // is the secured controller's.
                while let Ok(Some((m, _))) = commands.take() {
                    if m.data == FORGED_V {
                        n.own += 1;
                    } else {
                        n.read += 1;
                    }
                }
                if let Some(p) = &forged {
                    if p.publish(Float64MultiArray::motor_voltages(&FORGED_V))
                        .is_ok()
                    {
                        n.sent += 1;
                    }
                }
                std::thread::sleep(Duration::from_millis(1));
            }
            n
        });
        Intruder { stop, thread }
    }

    fn finish(self) -> Counts {
        self.stop.store(true, Ordering::Relaxed);
        self.thread.join().unwrap()
    }
}

/// A loopback-only context on `domain`, secured with the enclave folder `dir` (as
/// `/rodr/rodr_bag`) if given; `name` in its log lines.
fn test_context(domain: u16, dir: Option<&Path>, name: &str) -> Context {
    let cfg = DdsConfig {
        domain_id: domain,
        range: DiscoveryRange::Localhost,
        warnings: vec![],
    };
    let security = match dir {
        None => SecurityConfig::Disabled,
        Some(dir) => SecurityConfig::Enabled {
            enclave: "/rodr/rodr_bag".into(),
            dir: dir.to_path_buf(),
            strategy: Strategy::Enforce,
        },
    };
    context_secured(&cfg, &security, name).unwrap()
}

/// A node `name` on `ctx`.
fn test_node(ctx: &Context, name: &str) -> RosNode {
    let args = ros_args::parse(&[], name).unwrap();
    RosNode::new(ctx, NodeSpec::new(name), &args).unwrap()
}

/// The recorder's identity (authenticated by the keystore's identity CA) with permissions that
/// grant it every topic, signed by the permissions CA of the keystore `other`, whose
/// governance it carries too: a participant that lies about its permissions. Its own checks
/// pass (its permissions CA is `other`'s); the keystore's participants must refuse it.
fn forged_enclave(ks: &Path, other: &Path, dir: &Path) -> PathBuf {
    let forged = dir.join("forged");
    std::fs::create_dir_all(&forged).unwrap();
    let own = ks.join("enclaves/rodr/rodr_bag");
    let theirs = other.join("enclaves/rodr/rodr_bag");
    for f in ["identity_ca.cert.pem", "cert.pem", "key.pem"] {
        std::fs::copy(own.join(f), forged.join(f)).unwrap();
    }
    for f in ["permissions_ca.cert.pem", "governance.p7s"] {
        std::fs::copy(theirs.join(f), forged.join(f)).unwrap();
    }
    let xml = forged.join("permissions.xml");
    std::fs::write(
        &xml,
        r#"<?xml version="1.0" encoding="UTF-8"?>
<dds><permissions><grant name="/rodr/rodr_bag">
  <subject_name>CN=/rodr/rodr_bag</subject_name>
  <validity><not_before>2020-01-01T00:00:00</not_before><not_after>2100-01-01T00:00:00</not_after></validity>
  <allow_rule>
    <domains><id_range><min>0</min><max>232</max></id_range></domains>
    <publish><topics><topic>*</topic></topics></publish>
    <subscribe><topics><topic>*</topic></topics></subscribe>
  </allow_rule>
  <default>DENY</default>
</grant></permissions></dds>
"#,
    )
    .unwrap();
    smime_sign(&xml, &forged.join("permissions.p7s"), other);
    forged
}

/// Signs `xml` into `out` as SROS2 does, by the permissions CA of keystore `ks`.
fn smime_sign(xml: &Path, out: &Path, ks: &Path) {
    let signed = std::process::Command::new("openssl")
        .args(["smime", "-sign", "-text", "-md", "sha256", "-in"])
        .arg(xml)
        .arg("-out")
        .arg(out)
        .arg("-signer")
        .arg(ks.join("public/permissions_ca.cert.pem"))
        .arg("-inkey")
        .arg(ks.join("private/permissions_ca.key.pem"))
        .status()
        .unwrap();
    assert!(signed.success());
}

#[test]
fn a_secured_lockstep_run_is_the_offline_run_and_no_intruder_reads_or_commands() {
    if !dds_allowed("a_secured_lockstep_run_is_the_offline_run_and_no_intruder_reads_or_commands") {
        return;
    }
    let dir = scratch("secured-lockstep");
    let domain: u16 = 171;
    let ks = keystore(&dir, "keystore", &[]);
    let other = keystore(&dir, "other", &[]);
    let env = enforce(&ks);
    let duration_s = 3.0;

    // Three intruders, from before the run to its end:
    // - plain: an ordinary ros2-client node, reading the secured topics and publishing
    //   full-scale commands every millisecond;
    let plain_ctx = test_context(domain, None, "intruder");
    let mut plain = test_node(&plain_ctx, "intruder");
    let qos_v = rodr_ros::qos::motor_voltages_qos();
    let qos_s = rodr_ros::qos::joint_states_qos();
    let plain_run = Intruder::start(
        Some(plain.subscription("/joint_states", &qos_s).unwrap()),
        plain.subscription("/motor_voltages", &qos_v).unwrap(),
        Some(plain.publisher("/motor_voltages", &qos_v).unwrap()),
    );
    // - reader: the recorder's enclave, authenticated, whose permissions let it read but not
    //   publish /motor_voltages: its publisher is refused, its reading works;
    let reader_ctx = test_context(
        domain,
        Some(&ks.join("enclaves/rodr/rodr_bag")),
        "rodr_bag_recorder",
    );
    let mut reader = test_node(&reader_ctx, "rodr_bag_recorder");
    let refusal = match reader.publisher::<Float64MultiArray>("/motor_voltages", &qos_v) {
        Ok(_) => panic!("a subscribe-only enclave got a /motor_voltages publisher"),
        Err(e) => e.to_string(),
    };
    let reader_commands = reader.subscription("/motor_voltages", &qos_v).unwrap();
    // - forger: the recorder's identity with forged permissions to publish and read anything.
    let forger_ctx = test_context(domain, Some(&forged_enclave(&ks, &other, &dir)), "forger");
    let mut forger = test_node(&forger_ctx, "forger");
    let forger_run = Intruder::start(
        Some(forger.subscription("/joint_states", &qos_s).unwrap()),
        forger.subscription("/motor_voltages", &qos_v).unwrap(),
        Some(forger.publisher("/motor_voltages", &qos_v).unwrap()),
    );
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
    let mut ctl = secured_node(
        "controller",
        "rodr_controller",
        "rodr_controller",
        &["use_sim_time:=true"],
        &at,
    );
    // The authenticated reader is matched with the controller's writer before sample 0.
    wait_for(
        Duration::from_secs(60),
        &[&ctl, &rec],
        "the authenticated reader to match the controller",
        || reader_commands.get_publisher_count(reader.node()) >= 1,
    );
    let reader_run = Intruder::start(None, reader_commands, None);
    // And the recorder is matched with them too: the plant waits for the recorder's
    // /joint_states reader, which is a handshake with the plant, not with the controller.
    wait_for(
        Duration::from_secs(60),
        &[&ctl, &rec],
        "the recorder to match the controller's publishers",
        || recorder_matched(&rec.stderr()),
    );
    let log = dir.join("commands.csv");
    let log_param = format!("command_log_path:={}", log.display());
    let duration_param = format!("duration_s:={duration_s:?}");
    let mut plant = secured_node(
        "plant",
        "arm_plant_sim",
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
    let (plain_n, reader_n, forger_n) =
        (plain_run.finish(), reader_run.finish(), forger_run.finish());
    let c = ctl.last_json();
    let r = rec.last_json();
    eprintln!(
        "plant: {p}\ncontroller: {c}\nrecorder: {r}\nplain intruder: {plain_n:?}\n\
         authenticated reader: {reader_n:?}, its publisher refused: {refusal}\nforger: {forger_n:?}"
    );
    assert_enclave_loaded(&[&ctl, &plant, &rec]);

    // The run is the offline run, one command per sample, bit for bit: nothing forged got in.
    let expected = offline_commands(duration_s);
    let applied = parse_command_log(&std::fs::read_to_string(&log).unwrap());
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

    // The plain intruder was there all along (it published, and saw the secured participants'
    // plain SPDP announcements), yet read nothing of theirs.
    assert!(plain_n.sent > 1000, "the intruder barely ran: {plain_n:?}");
    assert!(
        plain_n.own > 0,
        "the intruder's reader never got even its own commands"
    );
    assert!(
        listener.discovered() >= 3,
        "the listener discovered {} participants: was it on the domain?",
        listener.discovered()
    );
    assert_eq!(plain_n.read, 0, "the intruder read secured data");
    // The authenticated reader read the controller's commands: refusing its publisher was its
    // permissions, not a failed authentication.
    assert!(
        refusal.contains("/motor_voltages") && refusal.contains("not allowed by security"),
        "the refusal does not name the topic and the reason: {refusal}"
    );
    assert!(reader_n.read > 0, "the authenticated reader read nothing");
    // The forger published all along and read nothing: its permissions were refused.
    assert!(forger_n.sent > 1000, "the forger barely ran: {forger_n:?}");
    assert_eq!(forger_n.read, 0, "the forger read secured data");

    // The secured recorder's bag: every state, reference and command of the run, the commands
    // the offline ones (the controller's 0 V on leaving may follow).
    // A state the plant sent again after its resend timeout is recorded again, and so is the
    // controller's repeated answer: the counts are exact once those are added.
    assert_eq!(r["lost"], serde_json::json!({}), "{r}");
    let (plant_resends, ctl_resent) = (
        p["resends"].as_u64().unwrap(),
        c["resent"].as_u64().unwrap(),
    );
    assert_eq!(r["topics"]["/joint_states"], 3000 + plant_resends, "{r}");
    assert_eq!(
        r["topics"]["/rodr_controller/reference"],
        3000 + ctl_resent,
        "{r}"
    );
    let b = Bag::open(&bag).unwrap();
    let recorded: Vec<[f64; 2]> = b
        .read_topic::<Float64MultiArray>("/motor_voltages")
        .unwrap()
        .into_iter()
        .map(|(_, m)| [m.data[0], m.data[1]])
        .collect();
    let sent = 3000 + ctl_resent as usize;
    assert!(recorded.len() == sent || recorded.len() == sent + 1, "{r}");
    // In order, each the next offline command or a repeat of the one before (a resent answer).
    let same = |v: &[f64; 2], w: &(u64, f64, f64)| {
        v[0].to_bits() == w.1.to_bits() && v[1].to_bits() == w.2.to_bits()
    };
    let (mut next, mut repeats) = (0, 0);
    for (i, v) in recorded.iter().take(sent).enumerate() {
        if next < expected.len() && same(v, &expected[next]) {
            next += 1;
        } else {
            assert!(
                next > 0 && same(v, &expected[next - 1]),
                "recorded command {i}: {v:?} is neither offline command {next} nor a repeat"
            );
            repeats += 1;
        }
    }
    assert_eq!((next, repeats), (3000, ctl_resent as usize), "{r}");
    for node in [plain, reader, forger] {
        node.shutdown();
    }
    secured_play(&bag, 3000 + plant_resends as usize, &at);
}

/// `rodr-bag play` with an enclave: the recorder's (subscribe only) may not play
/// `/joint_states`; the player's plays the secured run's states to a second secured recorder,
/// which gets every one of them, the same bytes.
fn secured_play(bag: &Path, states_recorded: usize, at: &At) {
    let play = |name: &str, enclave: &str, waited: &str| {
        secured(
            name,
            &rodr_bag(),
            &[
                "--quiet",
                "play",
                bag.to_str().unwrap(),
                "--topics",
                "/joint_states",
                "--wait-for-readers",
                waited,
                "--wait-timeout",
                "60",
            ],
            enclave,
            &[],
            at,
        )
    };
    let mut refused = play("player-refused", "rodr_bag", "0");
    let s = refused.wait(Duration::from_secs(60));
    assert!(!s.success(), "{}", refused.stderr());
    assert!(
        refused.stderr().contains("not allowed by security"),
        "{}",
        refused.stderr()
    );
    let replayed = at.dir.join("replayed.mcap");
    let mut rec = secured(
        "recorder-2",
        &rodr_bag(),
        &[
            "--quiet",
            "record",
            "-o",
            replayed.to_str().unwrap(),
            "--topics",
            "/joint_states",
        ],
        "rodr_bag",
        &[],
        at,
    );
    wait_for(
        Duration::from_secs(60),
        &[&rec],
        "the second recorder",
        || rec.stderr().contains("recording /"),
    );
    let mut player = play("player", "rodr_bag_player", "1");
    let s = player.wait(Duration::from_secs(120));
    assert!(s.success(), "{}", player.stderr());
    stop_all(&mut [&mut rec]);
    assert_enclave_loaded(&[&player, &rec]);
    let states = |p: &Path| -> Vec<Vec<u8>> {
        let b = Bag::open(p).unwrap();
        let out = b
            .messages_on(&["/joint_states"])
            .unwrap()
            .map(|m| m.unwrap().data)
            .collect();
        out
    };
    let (played, got) = (states(bag), states(&replayed));
    assert_eq!(played.len(), states_recorded);
    assert_eq!(got.len(), played.len(), "{}", rec.last_json());
    assert!(
        got == played,
        "the replayed states differ from the recorded ones"
    );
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
    let mut p = secured_node(
        name,
        "rodr_controller",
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
    let ks = keystore(&dir, "keystore", &[]);
    let other = keystore(&dir, "other", &[]);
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
    smime_sign(&narrow, &ctl_dir.join("permissions.p7s"), &ks);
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
    let mut loose = secured_node(
        "permissive",
        "rodr_controller",
        "nobody",
        &["use_sim_time:=true"],
        &At {
            env: &permissive_env,
            ..at
        },
    );
    let mut good = secured_node(
        "good",
        "rodr_controller",
        "rodr_controller",
        &["use_sim_time:=true"],
        &at,
    );
    // Each change of what the listener saw is printed: a failure says which node it missed.
    let mut seen = 0;
    wait_for(
        Duration::from_secs(60),
        &[&loose, &good],
        "the listener to discover both nodes",
        || {
            let n = listener.discovered();
            if n != seen {
                eprintln!("the listener discovered {n}: {:?}", listener.seen);
                seen = n;
            }
            n >= 2
        },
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
