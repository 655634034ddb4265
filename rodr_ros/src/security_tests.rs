//! Unit tests of `security.rs`: the configuration from the environment (rcl's rules) and the
//! checks of an enclave made by `launch_scripts/make_keystore.sh`, intact and broken.

use super::*;
use std::process::Command;

fn lookup(vars: &[(&str, &str)]) -> impl Fn(&str) -> Option<String> {
    let vars: Vec<(String, String)> = vars
        .iter()
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect();
    move |k| vars.iter().find(|(n, _)| n == k).map(|(_, v)| v.clone())
}

/// A fresh keystore from make_keystore.sh (extra arguments `args`) in `dir/name`.
fn keystore(dir: &Path, name: &str, args: &[&str]) -> PathBuf {
    let ks = dir.join(name);
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../launch_scripts/make_keystore.sh");
    let out = Command::new("bash")
        .arg(script)
        .arg(&ks)
        .args(args)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "make_keystore.sh: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    ks
}

fn enclave_dir(ks: &Path, node: &str) -> PathBuf {
    ks.join("enclaves/rodr").join(node)
}

/// The file an error names, and its reason.
fn file_error(e: SecurityError) -> (String, String) {
    match e {
        SecurityError::File { path, reason } => (
            path.file_name().unwrap().to_string_lossy().into_owned(),
            reason,
        ),
        other => panic!("not a file error: {other}"),
    }
}

#[test]
fn disabled_unless_enable_is_exactly_true() {
    for vars in [
        &[][..],
        &[("ROS_SECURITY_ENABLE", "false")],
        &[("ROS_SECURITY_ENABLE", "TRUE")],
        &[("ROS_SECURITY_ENABLE", "1")],
        &[("ROS_SECURITY_ENABLE", "")],
    ] {
        let mut all = vars.to_vec();
        all.extend([
            ("ROS_SECURITY_STRATEGY", "Enforce"),
            ("ROS_SECURITY_KEYSTORE", "/nonexistent"),
        ]);
        assert_eq!(
            SecurityConfig::from_lookup(lookup(&all), Some("/rodr/x")).unwrap(),
            SecurityConfig::Disabled,
            "{vars:?}"
        );
    }
}

#[test]
fn the_enclave_folder_comes_from_the_override_then_the_argument_then_root() {
    let d = tempfile::tempdir().unwrap();
    let ks = d.path();
    for e in ["enclaves/rodr/a", "enclaves/rodr/b"] {
        std::fs::create_dir_all(ks.join(e)).unwrap();
    }
    let ks_s = ks.to_str().unwrap();
    let base = [
        ("ROS_SECURITY_ENABLE", "true"),
        ("ROS_SECURITY_STRATEGY", "Enforce"),
        ("ROS_SECURITY_KEYSTORE", ks_s),
    ];
    let got = SecurityConfig::from_lookup(lookup(&base), Some("/rodr/a")).unwrap();
    assert_eq!(
        got,
        SecurityConfig::Enabled {
            enclave: "/rodr/a".into(),
            dir: ks.join("enclaves/rodr/a"),
            strategy: Strategy::Enforce
        }
    );
    let mut over = base.to_vec();
    over.push(("ROS_SECURITY_ENCLAVE_OVERRIDE", "/rodr/b"));
    let got = SecurityConfig::from_lookup(lookup(&over), Some("/rodr/a")).unwrap();
    assert!(
        matches!(&got, SecurityConfig::Enabled { enclave, dir, .. }
            if enclave == "/rodr/b" && dir == &ks.join("enclaves/rodr/b")),
        "{got:?}"
    );
    // No argument: the root enclave, the keystore's enclaves/ folder itself.
    let got = SecurityConfig::from_lookup(lookup(&base), None).unwrap();
    assert!(
        matches!(&got, SecurityConfig::Enabled { enclave, dir, .. }
            if enclave == "/" && dir == &ks.join("enclaves/")),
        "{got:?}"
    );
    // Anything but `Enforce` is permissive.
    let mut perm = base.to_vec();
    perm[1].1 = "enforce";
    let got = SecurityConfig::from_lookup(lookup(&perm), Some("/rodr/a")).unwrap();
    assert!(
        matches!(
            got,
            SecurityConfig::Enabled {
                strategy: Strategy::Permissive,
                ..
            }
        ),
        "{got:?}"
    );
}

#[test]
fn a_missing_enclave_is_an_error_with_enforce_and_a_warning_when_permissive() {
    let d = tempfile::tempdir().unwrap();
    let ks = d.path().to_str().unwrap();
    let enforce = [
        ("ROS_SECURITY_ENABLE", "true"),
        ("ROS_SECURITY_STRATEGY", "Enforce"),
        ("ROS_SECURITY_KEYSTORE", ks),
    ];
    let e = SecurityConfig::from_lookup(lookup(&enforce), Some("/rodr/nobody")).unwrap_err();
    assert!(matches!(e, SecurityError::NoEnclave(_)), "{e:?}");
    let text = e.to_string();
    assert!(
        text.contains("/rodr/nobody") && text.contains("enclaves/rodr/nobody"),
        "{text}"
    );
    // No keystore variable at all.
    let e = SecurityConfig::from_lookup(lookup(&enforce[..2]), Some("/rodr/x")).unwrap_err();
    assert!(e.to_string().contains("ROS_SECURITY_KEYSTORE"), "{e}");
    // Permissive: unsecured, with a warning that says so.
    let permissive = [
        ("ROS_SECURITY_ENABLE", "true"),
        ("ROS_SECURITY_KEYSTORE", ks),
    ];
    match SecurityConfig::from_lookup(lookup(&permissive), Some("/rodr/nobody")).unwrap() {
        SecurityConfig::Unsecured { warning } => {
            assert!(warning.contains("WITHOUT security"), "{warning}");
            assert!(warning.contains("/rodr/nobody"), "{warning}");
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn enclave_names_follow_rcl() {
    for good in ["/", "/rodr", "/rodr/rodr_controller", "/a_1/b2"] {
        assert!(validate_enclave_name(good).is_ok(), "{good}");
    }
    for bad in ["rodr", "/rodr/", "//rodr", "/rodr/x-y", "/1abc", "/a b", ""] {
        assert!(validate_enclave_name(bad).is_err(), "{bad}");
    }
    let vars = [("ROS_SECURITY_ENABLE", "true")];
    let e = SecurityConfig::from_lookup(lookup(&vars), Some("rodr/x")).unwrap_err();
    assert!(
        matches!(&e, SecurityError::BadEnclave { origin, .. } if *origin == "--enclave"),
        "{e:?}"
    );
}

#[test]
fn a_keystore_from_make_keystore_passes_for_every_enclave() {
    let d = tempfile::tempdir().unwrap();
    let ks = keystore(d.path(), "ks", &[]);
    for node in [
        "rodr_controller",
        "arm_plant_sim",
        "rodr_bag",
        "rodr_bag_player",
    ] {
        let s = check_enclave(&enclave_dir(&ks, node), 42).unwrap();
        assert_eq!(s.subject, format!("CN=/rodr/{node}"));
        assert_eq!(s.grant, format!("/rodr/{node}"));
    }
}

#[test]
fn each_missing_or_garbage_file_is_named() {
    let d = tempfile::tempdir().unwrap();
    let ks = keystore(d.path(), "ks", &[]);
    let dir = enclave_dir(&ks, "rodr_controller");
    for f in ENCLAVE_FILES {
        let saved = std::fs::read(dir.join(f)).unwrap();
        std::fs::remove_file(dir.join(f)).unwrap();
        let (file, reason) = file_error(check_enclave(&dir, 0).unwrap_err());
        assert_eq!(file, f);
        assert!(reason.contains("cannot read"), "{f}: {reason}");
        std::fs::write(
            dir.join(f),
            "-----BEGIN CERTIFICATE-----\ngarbage\n-----END CERTIFICATE-----\n",
        )
        .unwrap();
        let (file, reason) = file_error(check_enclave(&dir, 0).unwrap_err());
        assert_eq!(file, f, "{reason}");
        assert!(
            reason.contains("not a PEM") || reason.contains("not an S/MIME"),
            "{f}: {reason}"
        );
        std::fs::write(dir.join(f), "").unwrap();
        let (file, reason) = file_error(check_enclave(&dir, 0).unwrap_err());
        assert_eq!((file.as_str(), reason.as_str()), (f, "empty file"));
        std::fs::write(dir.join(f), saved).unwrap();
    }
    check_enclave(&dir, 0).unwrap();
}

#[test]
fn another_cas_identity_or_permissions_are_refused() {
    let d = tempfile::tempdir().unwrap();
    let ks = keystore(d.path(), "ks", &[]);
    let other = keystore(d.path(), "other", &[]);
    let dir = enclave_dir(&ks, "arm_plant_sim");
    let foreign = enclave_dir(&other, "arm_plant_sim");
    let swap = |f: &str| {
        let saved = std::fs::read(dir.join(f)).unwrap();
        std::fs::copy(foreign.join(f), dir.join(f)).unwrap();
        let e = check_enclave(&dir, 0).unwrap_err();
        std::fs::write(dir.join(f), saved).unwrap();
        file_error(e)
    };
    // An identity (with its own key) from the other keystore's CA.
    let saved_key = std::fs::read(dir.join("key.pem")).unwrap();
    std::fs::copy(foreign.join("key.pem"), dir.join("key.pem")).unwrap();
    let (file, reason) = swap("cert.pem");
    std::fs::write(dir.join("key.pem"), saved_key).unwrap();
    assert_eq!(file, "cert.pem");
    assert!(reason.contains("not signed by the identity CA"), "{reason}");
    // Our identity with another key.
    let (file, reason) = swap("key.pem");
    assert_eq!(file, "key.pem");
    assert!(reason.contains("does not belong to cert.pem"), "{reason}");
    for f in ["governance.p7s", "permissions.p7s"] {
        let (file, reason) = swap(f);
        assert_eq!(file, f);
        assert!(
            reason.contains("does not verify against the permissions CA"),
            "{reason}"
        );
    }
    check_enclave(&dir, 0).unwrap();
}

#[test]
fn permissions_of_another_enclave_and_a_domain_outside_the_governance_are_refused() {
    let d = tempfile::tempdir().unwrap();
    let ks = keystore(d.path(), "ks", &["--domain-max", "50"]);
    let dir = enclave_dir(&ks, "rodr_controller");
    // Signed by the right CA, but the grant names the plant.
    std::fs::copy(
        enclave_dir(&ks, "arm_plant_sim").join("permissions.p7s"),
        dir.join("permissions.p7s"),
    )
    .unwrap();
    let (file, reason) = file_error(check_enclave(&dir, 0).unwrap_err());
    assert_eq!(file, "permissions.p7s");
    assert!(
        reason.contains("no grant for the identity's subject CN=/rodr/rodr_controller")
            && reason.contains("CN=/rodr/arm_plant_sim"),
        "{reason}"
    );
    let dir = enclave_dir(&ks, "arm_plant_sim");
    check_enclave(&dir, 50).unwrap();
    let (file, reason) = file_error(check_enclave(&dir, 51).unwrap_err());
    assert_eq!(file, "governance.p7s");
    assert!(reason.contains("domain 51"), "{reason}");
}

#[test]
fn expired_certificates_and_grants_are_refused() {
    let d = tempfile::tempdir().unwrap();
    let ks = keystore(d.path(), "ks", &["--days", "1"]);
    let dir = enclave_dir(&ks, "rodr_controller");
    check_enclave(&dir, 0).unwrap();
    let later = Utc::now() + chrono::Duration::days(2);
    let (file, reason) = file_error(check_enclave_at(&dir, 0, later).unwrap_err());
    assert_eq!(file, "identity_ca.cert.pem");
    assert!(reason.contains("expired"), "{reason}");
    let earlier = Utc::now() - chrono::Duration::days(1);
    let (_, reason) = file_error(check_enclave_at(&dir, 0, earlier).unwrap_err());
    assert!(reason.contains("not valid before"), "{reason}");
}

#[test]
fn distinguished_names_compare_without_order_or_spaces() {
    assert_eq!(
        parse_dn("CN=/rodr/x, O=rodr"),
        parse_dn("o=rodr,commonName=/rodr/x")
    );
    assert_ne!(parse_dn("CN=/rodr/x"), parse_dn("CN=/rodr/y"));
    assert_eq!(
        parse_dn("CN=a\\,b"),
        vec![("CN".to_string(), "a,b".to_string())]
    );
    assert!(parse_xsd_datetime("2026-12-17T18:05:52").is_some());
    assert!(parse_xsd_datetime("2026-12-17T18:05:52+02:00").is_some());
    assert!(parse_xsd_datetime("2026-12-17T18:05:52.5Z").is_some());
    assert!(parse_xsd_datetime("yesterday").is_none());
}
