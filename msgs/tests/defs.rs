//! Definitions, type names and hashes; Time conversions; JointState helpers.
#![allow(clippy::unwrap_used)]

use std::collections::{BTreeSet, HashSet};

use msgs::*;

const SEP: &str =
    "================================================================================";
const PRIMITIVES: &[&str] = &[
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32",
    "uint32", "int64", "uint64", "string", "wstring",
];

/// Non-primitive field types of a .msg text, as `pkg/Type`.
fn deps(text: &str, pkg: &str) -> BTreeSet<String> {
    text.lines()
        .map(|l| l.split('#').next().unwrap().trim())
        .filter(|l| !l.is_empty())
        .map(|l| l.split_whitespace().next().unwrap())
        .map(|t| t.split('[').next().unwrap())
        .filter(|t| !PRIMITIVES.contains(t))
        .map(|t| {
            if t.contains('/') {
                t.to_owned()
            } else {
                format!("{pkg}/{t}")
            }
        })
        .collect()
}

/// The full text built as rosbag2's MCAP writer builds it: pre-order depth-first,
/// dependencies of each type in alphabetical order, each type once.
fn rebuild(root: &str) -> String {
    fn visit(t: &str, out: &mut String, seen: &mut HashSet<String>) {
        let text = own_text_for(t).unwrap_or_else(|| panic!("no text for {t}"));
        out.push_str(text);
        let pkg = t.split('/').next().unwrap();
        for d in deps(text, pkg) {
            if seen.insert(d.clone()) {
                out.push_str(&format!("{SEP}\nMSG: {d}\n"));
                visit(&d, out, seen);
            }
        }
    }
    let mut out = String::new();
    let mut seen = HashSet::from([root.replace("/msg/", "/")]);
    visit(root, &mut out, &mut seen);
    out
}

#[test]
fn definitions_follow_the_rosbag2_algorithm() {
    assert_eq!(ALL_TYPES.len(), 13);
    for t in ALL_TYPES {
        let def = definition_for(t).unwrap();
        assert_eq!(def, rebuild(t), "{t}");
        // Each dependency exactly once, and never the root itself.
        let msg_lines: Vec<&str> = def.lines().filter(|l| l.starts_with("MSG: ")).collect();
        let unique: HashSet<&&str> = msg_lines.iter().collect();
        assert_eq!(unique.len(), msg_lines.len(), "{t}");
        assert_eq!(def.matches(SEP).count(), msg_lines.len(), "{t}");
        assert!(!msg_lines.contains(&format!("MSG: {}", t.replace("/msg/", "/")).as_str()));
    }
}

#[test]
fn joint_state_definition_is_the_documented_text() {
    let expected = "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\n\
float64[] effort\n================================================================================\n\
MSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n\
================================================================================\n\
MSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n";
    assert_eq!(JointState::DEFINITION, expected);
}

#[test]
fn root_texts_and_dependencies() {
    let cases: &[(&str, &str, &[&str])] = &[
        (
            Float64MultiArray::DEFINITION,
            "MultiArrayLayout layout\nfloat64[] data\n",
            &["std_msgs/MultiArrayLayout", "std_msgs/MultiArrayDimension"],
        ),
        (
            Clock::DEFINITION,
            "builtin_interfaces/Time clock\n",
            &["builtin_interfaces/Time"],
        ),
        (
            ParameterEvent::DEFINITION,
            "builtin_interfaces/Time stamp\nstring node\nParameter[] new_parameters\n",
            &[
                "builtin_interfaces/Time",
                "rcl_interfaces/Parameter",
                "rcl_interfaces/ParameterValue",
            ],
        ),
        (
            Log::DEFINITION,
            "uint8 DEBUG=10\n",
            &["builtin_interfaces/Time"],
        ),
        (Time::DEFINITION, "int32 sec\nuint32 nanosec\n", &[]),
    ];
    for (def, root, dependencies) in cases {
        assert!(def.starts_with(root), "{def}");
        let got: Vec<&str> = def
            .lines()
            .filter_map(|l| l.strip_prefix("MSG: "))
            .collect();
        assert_eq!(&got, dependencies);
    }
    assert!(Log::DEFINITION.contains("\nuint8 level\nstring name\nstring msg\n"));
    assert!(ParameterValueMsg::DEFINITION.contains("\nbyte[] byte_array_value\n"));
}

#[test]
fn names_and_lookups() {
    assert_eq!(JointState::ROS_TYPE, "sensor_msgs/msg/JointState");
    assert_eq!(JointState::PACKAGE, "sensor_msgs");
    assert_eq!(JointState::NAME, "JointState");
    assert_eq!(Clock::ROS_TYPE, "rosgraph_msgs/msg/Clock");
    assert_eq!(
        ParameterValueMsg::ROS_TYPE,
        "rcl_interfaces/msg/ParameterValue"
    );
    assert_eq!(Log::ROS_TYPE, "rcl_interfaces/msg/Log");
    for short in [
        "std_msgs/Float64MultiArray",
        "std_msgs/msg/Float64MultiArray",
    ] {
        assert_eq!(definition_for(short), Some(Float64MultiArray::DEFINITION));
        assert_eq!(type_hash_for(short), Float64MultiArray::TYPE_HASH);
    }
    assert_eq!(
        type_hash_for("sensor_msgs/JointState"),
        Some("RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e")
    );
    assert_eq!(
        type_hash_for("std_msgs/msg/Float64MultiArray"),
        Some("RIHS01_1025ddc6b9552d191f89ef1a8d2f60f3d373e28b283d8891ddcc974e8c55397f")
    );
    assert_eq!(
        type_hash_for("rosgraph_msgs/msg/Clock"),
        Some("RIHS01_692f7a66e93a3c83e71765d033b60349ba68023a8c689a79e48078bcb5c58564")
    );
    for bad in [
        "",
        "JointState",
        "sensor_msgs/srv/JointState",
        "x/msg/JointState",
        "a/b/c/d",
    ] {
        assert_eq!(definition_for(bad), None, "{bad}");
        assert_eq!(type_hash_for(bad), None, "{bad}");
    }
    let hashes: HashSet<&str> = ALL_TYPES
        .iter()
        .map(|t| type_hash_for(t).unwrap())
        .collect();
    assert_eq!(hashes.len(), ALL_TYPES.len());
    for h in hashes {
        assert!(h.starts_with("RIHS01_") && h.len() == 71);
        assert!(h[7..]
            .bytes()
            .all(|b| b.is_ascii_hexdigit() && !b.is_ascii_uppercase()));
    }
}

#[test]
fn time_nanos_round_trip_and_floor() {
    assert_eq!(Time::from_nanos(-1), Time::new(-1, 999_999_999));
    assert_eq!(Time::from_nanos(-1_000_000_000), Time::new(-1, 0));
    assert_eq!(Time::from_nanos(-1_000_000_001), Time::new(-2, 999_999_999));
    assert_eq!(Time::from_nanos(1_500_000_000), Time::new(1, 500_000_000));
    for ns in [
        0,
        1,
        -1,
        999_999_999,
        1_000_000_000,
        -999_999_999,
        1_700_000_000_123_456_789,
        -1_700_000_000_123_456_789,
        Time::MAX.as_nanos(),
        Time::MIN.as_nanos(),
    ] {
        let t = Time::from_nanos(ns);
        assert!(t.nanosec < 1_000_000_000);
        assert_eq!(t.as_nanos(), ns, "{ns}");
        assert_eq!(Time::checked_from_nanos(ns), Some(t));
    }
    assert_eq!(Time::from_nanos(i64::MAX), Time::MAX);
    assert_eq!(Time::from_nanos(i64::MIN), Time::MIN);
    assert_eq!(Time::checked_from_nanos(Time::MAX.as_nanos() + 1), None);
    assert!(Time::from_nanos(-1) < Time::ZERO && Time::ZERO < Time::from_nanos(1));
}

#[test]
fn time_from_seconds() {
    assert_eq!(Time::from_sec_f64(1.5), Time::new(1, 500_000_000));
    assert_eq!(Time::from_sec_f64(-0.25), Time::new(-1, 750_000_000));
    assert_eq!(Time::from_sec_f64(0.001), Time::new(0, 1_000_000));
    assert_eq!(Time::from_sec_f64(40.0), Time::new(40, 0));
    assert_eq!(Time::from_sec_f64(f64::NAN), Time::ZERO);
    assert_eq!(Time::from_sec_f64(f64::INFINITY), Time::MAX);
    assert_eq!(Time::from_sec_f64(-1e300), Time::MIN);
    assert_eq!(Time::new(2, 250_000_000).as_sec_f64(), 2.25);
}

#[test]
fn joint_state_helpers() {
    let mut js = JointState {
        header: Header::default(),
        name: vec!["joint2".into(), "joint1".into()],
        position: vec![0.1, 0.2],
        velocity: vec![0.0, 0.0],
        effort: vec![],
    };
    assert_eq!(js.index_of("joint1"), Some(1));
    assert_eq!(js.index_of("joint2"), Some(0));
    assert_eq!(js.index_of("joint3"), None);
    assert!(js.check_finite().is_ok());
    assert!(js.check_lengths().is_ok());
    js.velocity[1] = f64::NAN;
    assert!(matches!(
        js.check_finite(),
        Err(MsgError::NonFinite {
            field: "velocity",
            index: 1,
            ..
        })
    ));
    js.velocity[1] = 0.0;
    js.effort = vec![0.0, f64::NEG_INFINITY];
    assert!(matches!(
        js.check_finite(),
        Err(MsgError::NonFinite { field: "effort", index: 1, value }) if value == f64::NEG_INFINITY
    ));
    js.effort = vec![1.0];
    assert!(matches!(
        js.check_lengths(),
        Err(MsgError::LengthMismatch {
            field: "effort",
            len: 1,
            expected: 2
        })
    ));
    js.effort.clear();
    js.position.pop();
    assert!(matches!(
        js.check_lengths(),
        Err(MsgError::LengthMismatch {
            field: "position",
            len: 1,
            expected: 2
        })
    ));
}

#[test]
fn motor_voltages_layout() {
    let m = Float64MultiArray::motor_voltages(&[3.0, -4.0]);
    assert_eq!(m.data, vec![3.0, -4.0]);
    assert_eq!(m.layout.data_offset, 0);
    assert_eq!(
        m.layout.dim,
        vec![MultiArrayDimension {
            label: "motor".into(),
            size: 2,
            stride: 2
        }]
    );
}
