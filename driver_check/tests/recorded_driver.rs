//! `rodr-driver-check --bag` on recordings of drivers written here: a correct one passes, each
//! fault (velocity in deg/s, a joint name the controller does not know, stamps from another
//! clock) is named with exit 2, and bad input exits 2 with the reason.
#![allow(clippy::unwrap_used)]

use bags::qos::default_offered_qos_yaml;
use bags::BagWriter;
use msgs::{Header, JointState, Time};
use std::path::{Path, PathBuf};
use std::process::Command;

/// Wall-clock-like ROS time of the first sample, ns.
const T0: i64 = 1_800_000_000_000_000_000;

#[derive(Clone, Copy)]
enum Fault {
    None,
    DegreesPerSecond,
    UnknownName,
    OtherClock,
}

/// 2 s of a 1 kHz driver: q_i = 0.5 sin(π t + i), received 200-350 µs after each stamp.
fn write_driver(path: &Path, fault: Fault) {
    let mut w = BagWriter::create(path).unwrap();
    let c = w
        .add_channel_for::<JointState>("/joint_states", &default_offered_qos_yaml(10))
        .unwrap();
    for k in 0..2000i64 {
        let t = k as f64 * 1e-3;
        let w_rad = std::f64::consts::PI;
        let q = [0.5 * (w_rad * t).sin(), 0.5 * (w_rad * t + 1.0).sin()];
        let mut v = [
            0.5 * w_rad * (w_rad * t).cos(),
            0.5 * w_rad * (w_rad * t + 1.0).cos(),
        ];
        if let Fault::DegreesPerSecond = fault {
            v = v.map(f64::to_degrees);
        }
        let taken = T0 + k * 1_000_000;
        let stamp = match fault {
            Fault::OtherClock => taken - T0 + 123_000_000_000, // the driver's boot clock
            _ => taken,
        };
        let second = match fault {
            Fault::UnknownName => "elbow",
            _ => "joint2",
        };
        let js = JointState {
            header: Header::new(Time::from_nanos(stamp), ""),
            name: vec!["joint1".into(), second.into()],
            position: q.to_vec(),
            velocity: v.to_vec(),
            effort: vec![],
        };
        let arrival = (taken + 200_000 + (k % 4) * 50_000) as u64;
        w.write(c, arrival, arrival, &js).unwrap();
    }
    w.finish().unwrap();
}

fn check(bag: &Path, extra: &[&str]) -> (i32, serde_json::Value, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_rodr-driver-check"))
        .arg("--bag")
        .arg(bag)
        .arg("--json")
        .args(extra)
        .output()
        .unwrap();
    let out = String::from_utf8_lossy(&o.stdout).into_owned();
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    let json = serde_json::from_str(out.trim()).unwrap_or(serde_json::Value::Null);
    (o.status.code().unwrap_or(-1), json, err)
}

fn failed_checks(j: &serde_json::Value) -> Vec<String> {
    j["findings"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|f| f["verdict"] == "fail")
        .map(|f| {
            format!(
                "{}: {}",
                f["check"].as_str().unwrap(),
                f["detail"].as_str().unwrap()
            )
        })
        .collect()
}

fn dir() -> PathBuf {
    let d = std::env::temp_dir().join(format!("rodr-driver-check-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn a_correct_driver_passes_and_each_fault_is_named() {
    let d = dir();
    let good = d.join("good.mcap");
    write_driver(&good, Fault::None);
    let (code, j, err) = check(&good, &[]);
    assert_eq!(code, 0, "{j}\n{err}");
    assert_eq!(j["verdict"], "pass", "{j}");
    assert_eq!(j["samples"], 2000);

    for (fault, name, word) in [
        (Fault::DegreesPerSecond, "deg.mcap", "deg/s"),
        (Fault::UnknownName, "names.mcap", "missing [\"joint2\"]"),
        (Fault::OtherClock, "clock.mcap", "not this host's ROS time"),
    ] {
        let p = d.join(name);
        write_driver(&p, fault);
        let (code, j, err) = check(&p, &[]);
        assert_eq!(code, 2, "{name}: {j}\n{err}");
        let failed = failed_checks(&j);
        assert!(
            failed.iter().any(|f| f.contains(word)),
            "{name}: {failed:?}"
        );
    }
    // The controller's σ is 2 ms but the driver runs at 1 kHz.
    let slow = params_file(&d, "slow.yaml", "sigma_s: 0.002");
    let (code, j, _) = check(&good, &["--params-file", &slow]);
    assert_eq!(code, 2);
    assert!(
        failed_checks(&j).iter().any(|f| f.starts_with("period")),
        "{j}"
    );
}

#[test]
fn bad_input_exits_2_naming_the_problem() {
    let d = dir();
    let good = d.join("input.mcap");
    write_driver(&good, Fault::None);
    let negative = params_file(&d, "negative.yaml", "sigma_s: -1.0");
    let one_joint = params_file(&d, "one.yaml", "joint_names: [a]");
    let missing = d.join("none.yaml").display().to_string();
    for (args, word) in [
        (vec!["--params-file", &negative], "sigma_s"),
        (vec!["--params-file", &one_joint], "joint_names"),
        (vec!["--params-file", &missing], "none.yaml"),
        (vec!["--topic", "/nothing"], "no topic /nothing"),
    ] {
        let (code, _, err) = check(&good, &args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(err.contains(word), "{args:?}: {err}");
    }
    let (code, _, err) = check(&d.join("missing.mcap"), &[]);
    assert_eq!(code, 2);
    assert!(err.contains("missing.mcap"), "{err}");
    let o = Command::new(env!("CARGO_BIN_EXE_rodr-driver-check"))
        .args(["--bag", "x", "--bogus"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    // Live-mode arguments are checked before the domain is joined: nothing is sent (these run
    // outside the loopback namespace, so a DDS participant here would be a bug).
    let limit = params_file(&d, "limit.yaml", "voltage_limit_v: 24.0");
    for (args, word) in [
        (
            vec!["--excite", "--max-voltage", "30", "--params-file", &limit],
            "--max-voltage 30",
        ),
        (
            vec!["--excite", "--max-voltage", "nan"],
            "--max-voltage NaN",
        ),
        (vec!["--listen-s", "0"], "--listen-s 0"),
        (
            vec!["--excite", "--max-travel-rad=-1"],
            "--max-travel-rad -1",
        ),
        (
            vec!["--write-params", "/nonexistent/dir/x.yaml"],
            "no directory",
        ),
        (vec!["--bag", "x", "--excite"], "cannot be used"),
        (vec!["--realtime-priority", "100"], "--realtime-priority"),
    ] {
        let o = Command::new(env!("CARGO_BIN_EXE_rodr-driver-check"))
            .args(&args)
            .env("ROS_DOMAIN_ID", "231")
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(word), "{args:?}: {err}");
    }
}

/// A controller params file with `body` (one line) under its section.
fn params_file(d: &std::path::Path, name: &str, body: &str) -> String {
    let p = d.join(name);
    let text = format!("rodr_controller:\n  ros__parameters:\n    {body}\n");
    std::fs::write(&p, text).unwrap();
    p.display().to_string()
}
