//! The minimal reproducer of two RustDDS 0.15.1 DDS Security limits.
//!
//! Two participants on loopback, both secured with enclaves of a `make_keystore.sh` keystore
//! (RTPS messages encrypted, payload protection NONE): A (the plant's enclave, which may
//! publish and read `rt/clock`) has a reliable keep-last-1 writer of `rt/clock`, as the plant
//! has; B (the controller's enclave) reads it. Three cases, each in a process of its own:
//! - `one-remote-reader`: B has one reader: it gets every sample;
//! - `two-remote-readers`: B has two readers of `rt/clock` (a ros2-client node always has one,
//!   its spinner's, so a node that also subscribes has two): **neither gets anything**;
//! - `own-reader`: A also reads its own `rt/clock`: B's reader gets every sample, A's own reader
//!   nothing.
//!
//! The second is why a secured recorder's bag has no `/clock` (the recorder reads `/clock`, and
//! so does its spinner) and why a secured rodr node runs no Cyclone-mapping parameter bridge (the
//! bridge and the service would be two readers of the request topic). Unsecured, every case
//! delivers everything (run with `--unsecured`).
//!
//! `launch_scripts/netns.sh cargo bench --offline -p rodr_ros --bench secured_matching [-- --unsecured]`
//! (needs `openssl` for the keystore; prints one line per case).

use std::{
    net::IpAddr,
    path::{Path, PathBuf},
    process::Command,
    thread,
    time::{Duration, Instant},
};

use rustdds::{
    policy::{Durability, History, Reliability},
    DomainParticipant, DomainParticipantBuilder, DomainParticipantSecurityConfigFiles, QosPolicies,
    QosPolicyBuilder, TopicKind,
};
use serde::{Deserialize, Serialize};

/// `builtin_interfaces/msg/Time`, the payload of `rosgraph_msgs/msg/Clock`.
#[derive(Serialize, Deserialize, Clone, Copy)]
struct Clock {
    sec: i32,
    nanosec: u32,
}

const SAMPLES: u32 = 200;

/// The plant's `/clock` writer: reliable, volatile, keep last 1.
fn qos() -> QosPolicies {
    qos_depth(1)
}

fn qos_depth(depth: i32) -> QosPolicies {
    QosPolicyBuilder::new()
        .reliability(Reliability::Reliable {
            max_blocking_time: rustdds::Duration::from_millis(100),
        })
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth })
        .build()
}

fn participant(domain: u16, enclave: Option<&Path>) -> Result<DomainParticipant, String> {
    let mut b =
        DomainParticipantBuilder::new(domain).with_only_networks([IpAddr::from([127, 0, 0, 1])]);
    if let Some(dir) = enclave {
        b = b.builtin_security(
            DomainParticipantSecurityConfigFiles::with_ros_default_names(dir, String::new()),
        );
    }
    b.build().map_err(|e| format!("participant: {e}"))
}

/// Each case's readers.
#[derive(Clone, Copy, PartialEq)]
enum Case {
    OneRemoteReader,
    TwoRemoteReaders,
    OwnReader,
}

const CASES: [(&str, Case); 3] = [
    ("one-remote-reader", Case::OneRemoteReader),
    ("two-remote-readers", Case::TwoRemoteReaders),
    ("own-reader", Case::OwnReader),
];

type Reader = rustdds::no_key::DataReader<Clock>;

fn reader(dp: &DomainParticipant, type_name: &str, q: &QosPolicies) -> Result<Reader, String> {
    let topic = dp
        .create_topic("rt/clock".into(), type_name.into(), q, TopicKind::NoKey)
        .map_err(|e| format!("topic: {e}"))?;
    dp.create_subscriber(q)
        .map_err(|e| e.to_string())?
        .create_datareader_no_key_cdr::<Clock>(&topic, None)
        .map_err(|e| format!("reader: {e}"))
}

/// One case: how many of the samples each reader took (B's first, then the second one).
fn case(keystore: Option<&Path>, case: Case) -> Result<(u32, u32), String> {
    let enclave = |n: &str| keystore.map(|k| k.join("enclaves/rodr").join(n));
    let a = participant(92, enclave("arm_plant_sim").as_deref())?;
    let b = participant(92, enclave("rodr_controller").as_deref())?;
    let q = qos();
    let topic = a
        .create_topic(
            "rt/clock".into(),
            "rosgraph_msgs::msg::dds_::Clock_".into(),
            &q,
            TopicKind::NoKey,
        )
        .map_err(|e| format!("topic: {e}"))?;
    let writer = a
        .create_publisher(&q)
        .map_err(|e| e.to_string())?
        .create_datawriter_no_key_cdr::<Clock>(&topic, None)
        .map_err(|e| format!("writer: {e}"))?;
    let mut first = reader(&b, "rosgraph_msgs::msg::dds_::Clock_", &q)?;
    // The second reader reads as ros2-client's spinner does: builtin_interfaces/Time.
    let spinner_type = "builtin_interfaces::msg::dds_::Time_";
    let mut second = match case {
        Case::OneRemoteReader => None,
        Case::TwoRemoteReaders => Some(reader(&b, spinner_type, &q)?),
        Case::OwnReader => Some(reader(&a, spinner_type, &q)?),
    };
    // Discovery and the handshakes: generous; then the samples at 100 Hz.
    thread::sleep(Duration::from_secs(6));
    let (mut got_first, mut got_second) = (0, 0);
    let mut drain = |first: &mut Reader, second: &mut Option<Reader>| {
        while let Ok(Some(_)) = first.take_next_sample() {
            got_first += 1;
        }
        if let Some(r) = second.as_mut() {
            while let Ok(Some(_)) = r.take_next_sample() {
                got_second += 1;
            }
        }
    };
    for k in 0..SAMPLES {
        let sample = Clock {
            sec: k as i32,
            nanosec: 0,
        };
        writer
            .write(sample, None)
            .map_err(|e| format!("write: {e}"))?;
        thread::sleep(Duration::from_millis(10));
        drain(&mut first, &mut second);
    }
    let until = Instant::now() + Duration::from_secs(2);
    while Instant::now() < until {
        drain(&mut first, &mut second);
        thread::sleep(Duration::from_millis(10));
    }
    Ok((got_first, got_second))
}

fn keystore() -> Result<PathBuf, String> {
    let dir = std::env::temp_dir().join(format!("rodr-secured-matching-{}", std::process::id()));
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../launch_scripts/make_keystore.sh");
    let out = Command::new("bash")
        .arg(script)
        .arg(&dir)
        .output()
        .map_err(|e| format!("make_keystore.sh: {e}"))?;
    if !out.status.success() {
        return Err(String::from_utf8_lossy(&out.stderr).into_owned());
    }
    Ok(dir)
}

fn main() -> Result<(), String> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let secured = !args.iter().any(|a| a == "--unsecured");
    if let Some(i) = args.iter().position(|a| a == "--case") {
        let name = args.get(i + 1).map(String::as_str).unwrap_or_default();
        let Some(&(name, c)) = CASES.iter().find(|(n, _)| *n == name) else {
            return Err(format!(
                "--case {name}: one of one-remote-reader, two-remote-readers, own-reader"
            ));
        };
        let ks = args.get(i + 2).map(PathBuf::from);
        let (first, second) = case(ks.as_deref(), c)?;
        let second = match c {
            Case::OneRemoteReader => String::new(),
            Case::TwoRemoteReaders => format!(", B's second reader {second} of {SAMPLES}"),
            Case::OwnReader => format!(", A's own reader {second} of {SAMPLES}"),
        };
        println!("{name:>18}: B's reader took {first} of {SAMPLES}{second}");
        return Ok(());
    }
    let ks = if secured { Some(keystore()?) } else { None };
    println!(
        "rt/clock, reliable, {SAMPLES} samples at 100 Hz, {}:",
        if secured {
            "both participants secured"
        } else {
            "unsecured"
        }
    );
    let me = std::env::current_exe().map_err(|e| e.to_string())?;
    for (c, _) in CASES {
        let mut cmd = Command::new(&me);
        cmd.args(["--case", c]);
        if let Some(k) = &ks {
            cmd.arg(k);
        }
        let status = cmd.status().map_err(|e| e.to_string())?;
        if !status.success() {
            return Err(format!("case {c} failed: {status}"));
        }
    }
    if let Some(k) = ks {
        let _ = std::fs::remove_dir_all(k);
    }
    Ok(())
}
