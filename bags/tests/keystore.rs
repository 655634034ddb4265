//! `launch_scripts/make_keystore.sh`: an SROS2 keystore from openssl alone. The layout is SROS2's,
//! every identity is signed by the identity CA (and not the permissions CA), governance and
//! permissions are S/MIME signed by the permissions CA, and the grants say who may publish what.
//! No DDS here: the secured nodes run end to end in `system_tests` (`dds_security`).
#![allow(clippy::unwrap_used)]

use test_support::bag_tools as support;

use std::path::{Path, PathBuf};
use std::process::Command;

use support::root;

const ENCLAVES: [&str; 4] = [
    "rodr_controller",
    "arm_plant_sim",
    "rodr_bag",
    "rodr_bag_player",
];
const FILES: [&str; 7] = [
    "cert.pem",
    "key.pem",
    "identity_ca.cert.pem",
    "permissions_ca.cert.pem",
    "governance.p7s",
    "permissions.xml",
    "permissions.p7s",
];

fn make(ks: &Path, extra: &[&str]) -> (Option<i32>, String) {
    let o = Command::new(root().join("launch_scripts/make_keystore.sh"))
        .arg(ks)
        .args(extra)
        .output()
        .unwrap();
    (
        o.status.code(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

fn openssl(args: &[&str]) -> (bool, String) {
    let o = Command::new("openssl").args(args).output().unwrap();
    (
        o.status.success(),
        String::from_utf8_lossy(&o.stdout).into_owned() + &String::from_utf8_lossy(&o.stderr),
    )
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// The topics of one `<publish>` or `<subscribe>` block of a permissions file.
fn topics(xml: &str, block: &str) -> Vec<String> {
    let Some(start) = xml.find(&format!("<{block}>")) else {
        return Vec::new();
    };
    let end = xml[start..].find(&format!("</{block}>")).unwrap() + start;
    xml[start..end]
        .split("<topic>")
        .skip(1)
        .map(|t| t.split("</topic>").next().unwrap().to_string())
        .collect()
}

fn enclave(ks: &Path, name: &str) -> PathBuf {
    ks.join("enclaves/rodr").join(name)
}

#[test]
fn the_keystore_has_sros2_layout_valid_signatures_and_the_grants() {
    let d = tempfile::tempdir().unwrap();
    let ks = d.path().join("keystore");
    let (code, err) = make(&ks, &[]);
    assert_eq!(code, Some(0), "{err}");
    let id_ca = ks.join("public/identity_ca.cert.pem");
    let perm_ca = ks.join("public/permissions_ca.cert.pem");
    let (ok, out) = openssl(&[
        "smime",
        "-verify",
        "-in",
        s(&ks.join("enclaves/governance.p7s")),
        "-CAfile",
        s(&perm_ca),
    ]);
    assert!(ok, "{out}");
    assert!(out.contains("<enable_join_access_control>true"), "{out}");
    assert!(out.contains("<rtps_protection_kind>ENCRYPT"), "{out}");
    assert!(out.contains("<data_protection_kind>NONE"), "{out}");
    for name in ENCLAVES {
        let dir = enclave(&ks, name);
        for f in FILES {
            assert!(dir.join(f).is_file(), "{name}: no {f}");
        }
        let cert = dir.join("cert.pem");
        let (ok, out) = openssl(&["verify", "-CAfile", s(&id_ca), s(&cert)]);
        assert!(ok, "{name}: {out}");
        // Signed by the identity CA, not by the permissions CA: the check can fail.
        let (ok, _) = openssl(&["verify", "-CAfile", s(&perm_ca), s(&cert)]);
        assert!(
            !ok,
            "{name}: its identity verifies against the permissions CA"
        );
        let (ok, subject) = openssl(&["x509", "-in", s(&cert), "-noout", "-subject"]);
        assert!(
            ok && subject.contains(&format!("/rodr/{name}")),
            "{subject}"
        );
        let (ok, out) = openssl(&[
            "smime",
            "-verify",
            "-in",
            s(&dir.join("permissions.p7s")),
            "-CAfile",
            s(&perm_ca),
        ]);
        assert!(ok, "{name}: {out}");
        assert!(out.contains(&format!("<subject_name>CN=/rodr/{name}</subject_name>")));
        let (ok, _) = openssl(&[
            "smime",
            "-verify",
            "-in",
            s(&dir.join("permissions.p7s")),
            "-CAfile",
            s(&id_ca),
        ]);
        assert!(!ok, "{name}: permissions verify against the identity CA");
    }
    let xml =
        |name: &str| std::fs::read_to_string(enclave(&ks, name).join("permissions.xml")).unwrap();
    let (ctl, plant, bag, player) = (
        xml("rodr_controller"),
        xml("arm_plant_sim"),
        xml("rodr_bag"),
        xml("rodr_bag_player"),
    );
    let has = |list: &[String], t: &str| list.iter().any(|x| x == t);
    // Only the controller may move the motors; only the plant (or a driver) states the arm.
    assert!(has(&topics(&ctl, "publish"), "rt/motor_voltages"));
    assert!(!has(&topics(&plant, "publish"), "rt/motor_voltages"));
    assert!(!has(&topics(&bag, "publish"), "rt/motor_voltages"));
    for t in ["rt/joint_states", "rt/clock"] {
        assert!(has(&topics(&plant, "publish"), t));
        assert!(!has(&topics(&ctl, "publish"), t));
        assert!(!has(&topics(&bag, "publish"), t));
        assert!(has(&topics(&bag, "subscribe"), t));
    }
    // The player publishes every topic it may play, and reads none of them.
    for t in [
        "rt/joint_states",
        "rt/clock",
        "rt/motor_voltages",
        "rt/rodr_controller/reference",
    ] {
        assert!(has(&topics(&player, "publish"), t), "player: {t}");
    }
    assert!(!has(&topics(&player, "subscribe"), "rt/joint_states"));
    // Every node: discovery info, rosout, parameter events and its own parameter services (the
    // recorder's node is rodr_bag_recorder).
    for (name, node, x) in [
        ("rodr_controller", "rodr_controller", &ctl),
        ("arm_plant_sim", "arm_plant_sim", &plant),
        ("rodr_bag", "rodr_bag_recorder", &bag),
        ("rodr_bag_player", "rodr_bag_player", &player),
    ] {
        let p = topics(x, "publish");
        for t in ["ros_discovery_info", "rt/rosout", "rt/parameter_events"] {
            assert!(has(&p, t), "{name} lacks {t}");
        }
        assert!(has(&p, &format!("rr/{node}/get_parametersReply")), "{name}");
        assert!(has(
            &topics(x, "subscribe"),
            &format!("rq/{node}/set_parametersRequest")
        ));
        assert!(x.contains("<default>DENY</default>"));
    }
    // The recorder asks the nodes for their parameters.
    assert!(has(
        &topics(&bag, "publish"),
        "rq/rodr_controller/list_parametersRequest"
    ));
    assert!(has(
        &topics(&bag, "subscribe"),
        "rr/arm_plant_sim/get_parametersReply"
    ));
}

#[test]
fn validity_follows_days_and_bad_arguments_exit_2() {
    let d = tempfile::tempdir().unwrap();
    let ks = d.path().join("short");
    let (code, err) = make(&ks, &["--days", "1"]);
    assert_eq!(code, Some(0), "{err}");
    let cert = enclave(&ks, "rodr_controller").join("cert.pem");
    // Valid now and in 12 h, expired in 3 days.
    let (ok, out) = openssl(&["x509", "-in", s(&cert), "-noout", "-checkend", "43200"]);
    assert!(ok, "{out}");
    let (ok, _) = openssl(&["x509", "-in", s(&cert), "-noout", "-checkend", "259200"]);
    assert!(!ok, "a 1-day certificate is still valid in 3 days");
    // An existing keystore is never overwritten.
    let (code, err) = make(&ks, &[]);
    assert_eq!(code, Some(2));
    assert!(err.contains("exists"), "{err}");
    for args in [
        &["--days", "0"][..],
        &["--days", "x"],
        &["--domain-max", "300"],
        &["--bogus"],
    ] {
        let (code, err) = make(&d.path().join("other"), args);
        assert_eq!(code, Some(2), "{args:?}: {err}");
        assert!(
            !d.path().join("other/enclaves").exists(),
            "{args:?} left files"
        );
    }
}
