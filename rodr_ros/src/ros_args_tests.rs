use std::io::Write;

use super::*;

fn args(s: &[&str]) -> Vec<String> {
    s.iter().map(|a| a.to_string()).collect()
}

fn p(s: &[&str]) -> RosArgs {
    parse(&args(s), "ctl").unwrap()
}

fn err(s: &[&str]) -> RosArgsError {
    parse(&args(s), "ctl").unwrap_err()
}

fn file(text: &str) -> tempfile::NamedTempFile {
    let mut f = tempfile::Builder::new().suffix(".yaml").tempfile().unwrap();
    f.write_all(text.as_bytes()).unwrap();
    f
}

fn path(f: &tempfile::NamedTempFile) -> String {
    f.path().to_str().unwrap().to_string()
}

#[test]
fn no_ros_args_keeps_everything_in_rest() {
    let a = p(&["--foo", "bar", "-p", "x:=1"]);
    assert_eq!(a.rest, args(&["--foo", "bar", "-p", "x:=1"]));
    assert!(a.params.is_empty());
    assert_eq!(a.effective_node_name(), "ctl");
    assert_eq!(a.effective_namespace(), "/");
    assert_eq!(a.fully_qualified_name(), "/ctl");
}

#[test]
fn section_ends_at_double_dash_and_may_restart() {
    let a = p(&[
        "in1",
        "--ros-args",
        "-p",
        "a:=1",
        "--",
        "in2",
        "--ros-args",
        "-p",
        "b:=2",
    ]);
    assert_eq!(a.rest, args(&["in1", "in2"]));
    assert_eq!(a.param("a"), Some(&ParamValue::Integer(1)));
    assert_eq!(a.param("b"), Some(&ParamValue::Integer(2)));
    // A "--" outside a section is the user's.
    assert_eq!(p(&["--", "x"]).rest, args(&["--", "x"]));
}

#[test]
fn param_scalar_types() {
    let a = p(&[
        "--ros-args",
        "-p",
        "d:=1.5",
        "-p",
        "i:=3",
        "-p",
        "b:=true",
        "--param",
        "s:=hello",
        "-p",
        "neg:=-2",
        "-p",
        "e:=1e-3",
        "-p",
        "inf:=.inf",
        "-p",
        "q:='3'",
        "-p",
        "dq:=\"true\"",
        "-p",
        "sp:=hello world",
        "-p",
        "B:=False",
    ]);
    assert_eq!(a.param("d"), Some(&ParamValue::Double(1.5)));
    assert_eq!(a.param("i"), Some(&ParamValue::Integer(3)));
    assert_eq!(a.param("b"), Some(&ParamValue::Bool(true)));
    assert_eq!(a.param("B"), Some(&ParamValue::Bool(false)));
    assert_eq!(a.param("s"), Some(&ParamValue::String("hello".into())));
    assert_eq!(a.param("neg"), Some(&ParamValue::Integer(-2)));
    assert_eq!(a.param("e"), Some(&ParamValue::Double(1e-3)));
    assert_eq!(a.param("inf"), Some(&ParamValue::Double(f64::INFINITY)));
    assert_eq!(a.param("q"), Some(&ParamValue::String("3".into())));
    assert_eq!(a.param("dq"), Some(&ParamValue::String("true".into())));
    assert_eq!(
        a.param("sp"),
        Some(&ParamValue::String("hello world".into()))
    );
    assert_eq!(a.param_origins["d"], ParamOrigin::CommandLine);
}

#[test]
fn param_arrays() {
    let a = p(&[
        "--ros-args",
        "-p",
        "da:=[1.0, 2.0]",
        "-p",
        "ia:=[1,2,3]",
        "-p",
        "mix:=[1, 2.5]",
        "-p",
        "ba:=[true, false]",
        "-p",
        "sa:=[joint1, 'joint2']",
        "-p",
        "e:=[]",
        "-p",
        "quoted:=\"[1.0, 2.0]\"",
    ]);
    assert_eq!(
        a.param("da"),
        Some(&ParamValue::DoubleArray(vec![1.0, 2.0]))
    );
    assert_eq!(
        a.param("ia"),
        Some(&ParamValue::IntegerArray(vec![1, 2, 3]))
    );
    assert_eq!(
        a.param("mix"),
        Some(&ParamValue::DoubleArray(vec![1.0, 2.5]))
    );
    assert_eq!(
        a.param("ba"),
        Some(&ParamValue::BoolArray(vec![true, false]))
    );
    assert_eq!(
        a.param("sa"),
        Some(&ParamValue::StringArray(vec![
            "joint1".into(),
            "joint2".into()
        ]))
    );
    assert_eq!(a.param("e"), Some(&ParamValue::DoubleArray(vec![])));
    // Quotes that survive to the token make a string, as YAML says.
    assert_eq!(
        a.param("quoted"),
        Some(&ParamValue::String("[1.0, 2.0]".into()))
    );
}

#[test]
fn later_param_overrides_earlier_and_dotted_names() {
    let a = p(&[
        "--ros-args",
        "-p",
        "lq.q_diag:=[1,2,3,4]",
        "-p",
        "lq.q_diag:=[5.0, 6, 7, 8]",
    ]);
    assert_eq!(
        a.param("lq.q_diag"),
        Some(&ParamValue::DoubleArray(vec![5.0, 6.0, 7.0, 8.0]))
    );
}

#[test]
fn node_targeted_params_and_remaps() {
    let a = p(&[
        "--ros-args",
        "-p",
        "ctl:x:=1",
        "-p",
        "other:y:=2",
        "-r",
        "ctl:a:=b",
        "-r",
        "other:c:=d",
    ]);
    assert_eq!(a.param("x"), Some(&ParamValue::Integer(1)));
    assert_eq!(a.param("y"), None);
    assert_eq!(a.remaps, vec![("a".to_string(), "b".to_string())]);
}

#[test]
fn bad_param_forms() {
    assert!(matches!(
        err(&["--ros-args", "-p", "x=1"]),
        RosArgsError::MalformedRule { .. }
    ));
    assert!(matches!(
        err(&["--ros-args", "-p", ":=1"]),
        RosArgsError::MalformedRule { .. }
    ));
    assert!(matches!(
        err(&["--ros-args", "-p", "a..b:=1"]),
        RosArgsError::MalformedRule { .. }
    ));
    assert!(matches!(
        err(&["--ros-args", "-p", "a b:=1"]),
        RosArgsError::MalformedRule { .. }
    ));
    assert!(matches!(
        err(&["--ros-args", "-p", "9x:y:=1"]),
        RosArgsError::MalformedRule { .. }
    ));
    assert!(matches!(
        err(&["--ros-args", "-p", "x:="]),
        RosArgsError::InvalidValue { .. }
    ));
    assert!(matches!(
        err(&["--ros-args", "-p", "x:=[1, a]"]),
        RosArgsError::InvalidValue { .. }
    ));
    assert!(matches!(
        err(&["--ros-args", "-p", "x:=[[1]]"]),
        RosArgsError::InvalidValue { .. }
    ));
    assert!(matches!(
        err(&["--ros-args", "-p", "x:={a: 1}"]),
        RosArgsError::InvalidValue { .. }
    ));
    assert!(matches!(
        err(&["--ros-args", "-p", "x:=18446744073709551615"]),
        RosArgsError::InvalidValue { .. }
    ));
    assert!(matches!(err(&["--ros-args", "-p"]), RosArgsError::MissingValue(f) if f == "-p"));
    let msg = err(&["--ros-args", "-p", "x=1"]).to_string();
    assert!(msg.contains("x=1") && msg.contains("name:=value"), "{msg}");
}

#[test]
fn unknown_flags_are_errors() {
    let e = err(&["--ros-args", "--bogus"]);
    assert!(matches!(&e, RosArgsError::UnknownFlag(f) if f == "--bogus"));
    assert!(e.to_string().contains("--bogus"));
    assert!(matches!(
        err(&["--ros-args", "stray"]),
        RosArgsError::UnknownFlag(_)
    ));
    // The same token outside a section is fine.
    assert_eq!(p(&["--bogus"]).rest, args(&["--bogus"]));
}

#[test]
fn remaps_node_and_namespace() {
    let a = p(&[
        "--ros-args",
        "-r",
        "__node:=arm_ctl",
        "--remap",
        "__ns:=/arm",
        "-r",
        "joint_states:=/robot/joint_states",
        "-r",
        "rostopic://cmd:=~/voltages",
    ]);
    assert_eq!(a.node_name.as_deref(), Some("arm_ctl"));
    assert_eq!(a.namespace.as_deref(), Some("/arm"));
    assert_eq!(a.fully_qualified_name(), "/arm/arm_ctl");
    assert_eq!(a.remap_topic("joint_states"), "/robot/joint_states");
    // "/joint_states" is not "joint_states" expanded in /arm.
    assert_eq!(a.remap_topic("/joint_states"), "/joint_states");
    assert_eq!(a.remap_topic("cmd"), "/arm/arm_ctl/voltages");
    assert_eq!(a.remap_topic("/arm/cmd"), "/arm/arm_ctl/voltages");
    assert_eq!(a.remap_topic("~/reference"), "/arm/arm_ctl/reference");
    assert_eq!(a.remap_topic("other"), "/arm/other");
}

#[test]
fn remap_in_root_namespace_matches_absolute_names() {
    let a = p(&[
        "--ros-args",
        "-r",
        "joint_states:=/arm/joint_states",
        "-r",
        "x:=a",
        "-r",
        "x:=b",
    ]);
    assert_eq!(a.remap_topic("/joint_states"), "/arm/joint_states");
    assert_eq!(a.remap_topic("/motor_voltages"), "/motor_voltages");
    assert_eq!(a.remap_topic("~/reference"), "/ctl/reference");
    // First matching rule wins.
    assert_eq!(a.remap_topic("x"), "/a");
}

#[test]
fn node_targeted_name_remap_uses_default_name() {
    let a = p(&[
        "--ros-args",
        "-r",
        "other:__node:=zzz",
        "-r",
        "ctl:__node:=mine",
        "-r",
        "mine:t:=u",
    ]);
    assert_eq!(a.effective_node_name(), "mine");
    // Topic rules target the remapped name.
    assert_eq!(a.remaps, vec![("t".to_string(), "u".to_string())]);
}

#[test]
fn bad_remap_forms() {
    for bad in [
        "a",
        "a:=",
        "__ns:=relative",
        "__ns:=/trailing/",
        "__node:=9bad",
        "__node:=a/b",
        "a*:=b",
        "rosservice://s:=t",
        "a//b:=c",
        "bad-name:=c",
    ] {
        assert!(
            matches!(
                err(&["--ros-args", "-r", bad]),
                RosArgsError::MalformedRule { .. }
            ),
            "{bad}"
        );
    }
}

#[test]
fn log_level_enclave_and_log_flags() {
    let a = p(&[
        "--ros-args",
        "--log-level",
        "DEBUG",
        "--log-level",
        "rcl:=warn",
        "-e",
        "/enc",
        "--disable-rosout-logs",
        "--enable-stdout-logs",
        "--disable-external-lib-logs",
        "--log-file-name",
        "f",
        "--log-config-file",
        "c",
    ]);
    assert_eq!(a.log_level.as_deref(), Some("debug"));
    assert_eq!(
        a.logger_levels,
        vec![("rcl".to_string(), "warn".to_string())]
    );
    assert_eq!(a.enclave.as_deref(), Some("/enc"));
    assert_eq!(a.rosout_logs, Some(false));
    assert_eq!(a.stdout_logs, Some(true));
    assert_eq!(
        p(&["--ros-args", "--enclave", "x"]).enclave.as_deref(),
        Some("x")
    );
    assert!(matches!(
        err(&["--ros-args", "--log-level", "loud"]),
        RosArgsError::MalformedRule { .. }
    ));
    assert!(matches!(
        err(&["--ros-args", "--log-level", ":=info"]),
        RosArgsError::MalformedRule { .. }
    ));
    assert!(matches!(
        err(&["--ros-args", "--log-level"]),
        RosArgsError::MissingValue(_)
    ));
    assert!(matches!(
        err(&["--ros-args", "-e"]),
        RosArgsError::MissingValue(_)
    ));
}

#[test]
fn invalid_default_node_name() {
    assert!(matches!(
        parse(&[], "1abc"),
        Err(RosArgsError::InvalidNodeName(_))
    ));
    assert!(matches!(
        parse(&[], ""),
        Err(RosArgsError::InvalidNodeName(_))
    ));
}

#[test]
fn params_file_basic_nested_and_types() {
    let f = file(
        "ctl:\n  ros__parameters:\n    sigma_s: 0.002\n    n: 3\n    use_sim_time: true\n    \
         lq:\n      q_diag: [1.0e8, 1.0e8, 1.0e8, 1.0e8]\n      r_diag: [1, 1]\n    \
         joint_names: [a, b]\n    trajectory:\n      kind: waypoints\n",
    );
    let a = p(&["--ros-args", "--params-file", &path(&f)]);
    assert_eq!(a.param("sigma_s"), Some(&ParamValue::Double(0.002)));
    assert_eq!(a.param("n"), Some(&ParamValue::Integer(3)));
    assert_eq!(a.param("use_sim_time"), Some(&ParamValue::Bool(true)));
    assert_eq!(
        a.param("lq.q_diag"),
        Some(&ParamValue::DoubleArray(vec![1e8; 4]))
    );
    assert_eq!(
        a.param("lq.r_diag"),
        Some(&ParamValue::IntegerArray(vec![1, 1]))
    );
    assert_eq!(
        a.param("joint_names"),
        Some(&ParamValue::StringArray(vec!["a".into(), "b".into()]))
    );
    assert_eq!(
        a.param("trajectory.kind"),
        Some(&ParamValue::String("waypoints".into()))
    );
    assert_eq!(
        a.param_origins["sigma_s"],
        ParamOrigin::File(f.path().to_path_buf())
    );
    assert_eq!(a.params_files, vec![f.path().to_path_buf()]);
}

#[test]
fn params_file_sections_then_cli() {
    let f = file(
        "/**:\n  ros__parameters:\n    a: wild\n    b: wild\n    c: wild\n\
         /ctl:\n  ros__parameters:\n    a: node\n    b: node\n\
         other:\n  ros__parameters:\n    d: other\n",
    );
    let a = p(&["--ros-args", "-p", "b:=cli", "--params-file", &path(&f)]);
    assert_eq!(a.param("a"), Some(&ParamValue::String("node".into())));
    assert_eq!(a.param("b"), Some(&ParamValue::String("cli".into())));
    assert_eq!(a.param_origins["b"], ParamOrigin::CommandLine);
    assert_eq!(a.param("c"), Some(&ParamValue::String("wild".into())));
    assert_eq!(a.param("d"), None);
}

#[test]
fn later_params_file_overrides_earlier() {
    let f1 = file("ctl:\n  ros__parameters:\n    a: 1\n    b: 1\n");
    let f2 = file("/**:\n  ros__parameters:\n    a: 2\n");
    let a = p(&[
        "--ros-args",
        "--params-file",
        &path(&f1),
        "--params-file",
        &path(&f2),
    ]);
    assert_eq!(a.param("a"), Some(&ParamValue::Integer(2)));
    assert_eq!(a.param("b"), Some(&ParamValue::Integer(1)));
}

#[test]
fn params_file_namespaces_and_node_remap() {
    let f = file(
        "/arm/ctl:\n  ros__parameters:\n    a: 1\n\
         /arm:\n  renamed:\n    ros__parameters:\n      b: 2\n\
         ctl:\n  ros__parameters:\n    c: 3\n\
         /**/renamed:\n  ros__parameters:\n    w: 4\n\
         /arm/*:\n  ros__parameters:\n    s: 5\n",
    );
    // In /arm with the default name: /arm/ctl and /arm/* match; "ctl" means "/ctl".
    let a = p(&["--ros-args", "--params-file", &path(&f), "-r", "__ns:=/arm"]);
    assert_eq!(a.param("a"), Some(&ParamValue::Integer(1)));
    assert_eq!(a.param("s"), Some(&ParamValue::Integer(5)));
    assert_eq!(a.param("b"), None);
    assert_eq!(a.param("c"), None);
    assert_eq!(a.param("w"), None);
    // __node (given after the file) changes which sections apply.
    let a = p(&[
        "--ros-args",
        "--params-file",
        &path(&f),
        "-r",
        "__ns:=/arm",
        "-r",
        "__node:=renamed",
    ]);
    assert_eq!(a.param("a"), None);
    assert_eq!(a.param("b"), Some(&ParamValue::Integer(2)));
    assert_eq!(a.param("w"), Some(&ParamValue::Integer(4)));
    assert_eq!(a.param("s"), Some(&ParamValue::Integer(5)));
    // Root namespace: "ctl" is "/ctl".
    let a = p(&["--ros-args", "--params-file", &path(&f)]);
    assert_eq!(a.param("c"), Some(&ParamValue::Integer(3)));
    assert_eq!(a.param("a"), None);
}

#[test]
fn node_pattern_matching() {
    assert!(node_pattern_matches("/**", "/ctl"));
    assert!(node_pattern_matches("/**", "/a/b/ctl"));
    assert!(node_pattern_matches("/**/ctl", "/ctl"));
    assert!(node_pattern_matches("/**/ctl", "/a/b/ctl"));
    assert!(!node_pattern_matches("/**/ctl", "/a/ctl2"));
    assert!(node_pattern_matches("/*", "/ctl"));
    assert!(!node_pattern_matches("/*", "/a/ctl"));
    assert!(node_pattern_matches("/a/c*", "/a/ctl"));
    assert!(!node_pattern_matches("/a/c*", "/b/ctl"));
    assert!(node_pattern_matches("/ctl", "/ctl"));
    assert!(!node_pattern_matches("/ctl", "/a/ctl"));
}

#[test]
fn params_file_errors() {
    let missing = "/nonexistent/dir/params.yaml";
    let e = err(&["--ros-args", "--params-file", missing]);
    assert!(matches!(&e, RosArgsError::ParamsFileRead { .. }));
    assert!(e.to_string().contains(missing));

    let f = file("ctl:\n  ros__parameters:\n    a: [1, 2\n");
    assert!(matches!(
        err(&["--ros-args", "--params-file", &path(&f)]),
        RosArgsError::ParamsFileYaml { .. }
    ));

    for (text, needle) in [
        ("ctl:\n  a: 1\n", "has no 'ros__parameters'"),
        ("ctl:\n  params:\n    a: 1\n", "has no 'ros__parameters'"),
        ("ros__parameters:\n  a: 1\n", "at the top"),
        ("- a\n- b\n", "expected a map"),
        ("", "expected a map"),
        ("ctl:\n  ros__parameters: [1, 2]\n", "must be a map"),
        ("ctl: 3\n", "has no 'ros__parameters'"),
    ] {
        let f = file(text);
        let e = err(&["--ros-args", "--params-file", &path(&f)]);
        assert!(
            matches!(&e, RosArgsError::ParamsFileShape { .. }),
            "{text:?}: {e}"
        );
        assert!(e.to_string().contains(needle), "{text:?}: {e}");
    }

    let f = file("ctl:\n  ros__parameters:\n    a: [1, x]\n");
    let e = err(&["--ros-args", "--params-file", &path(&f)]);
    assert!(
        matches!(&e, RosArgsError::ParamsFileValue { name, .. } if name == "a"),
        "{e}"
    );
    let f = file("ctl:\n  ros__parameters:\n    a:\n      b: ~\n");
    let e = err(&["--ros-args", "--params-file", &path(&f)]);
    assert!(
        matches!(&e, RosArgsError::ParamsFileValue { name, .. } if name == "a.b"),
        "{e}"
    );
    // A bad section for another node is still an error: the file is broken.
    let f = file("other:\n  a: 1\nctl:\n  ros__parameters:\n    a: 1\n");
    assert!(matches!(
        err(&["--ros-args", "--params-file", &path(&f)]),
        RosArgsError::ParamsFileShape { .. }
    ));
    assert!(matches!(
        err(&["--ros-args", "--params-file"]),
        RosArgsError::MissingValue(_)
    ));
}

#[test]
fn empty_ros_parameters_is_fine() {
    let f = file("ctl:\n  ros__parameters:\n");
    assert!(p(&["--ros-args", "--params-file", &path(&f)])
        .params
        .is_empty());
}

#[test]
fn numeric_accessors_accept_integers() {
    assert_eq!(ParamValue::Integer(1).as_f64(), Some(1.0));
    assert_eq!(ParamValue::Double(0.5).as_f64(), Some(0.5));
    assert_eq!(ParamValue::String("1".into()).as_f64(), None);
    assert_eq!(
        ParamValue::IntegerArray(vec![1, 2]).as_f64_array(),
        Some(vec![1.0, 2.0])
    );
    assert_eq!(
        ParamValue::DoubleArray(vec![0.5]).as_f64_array(),
        Some(vec![0.5])
    );
    assert_eq!(ParamValue::BoolArray(vec![]).as_f64_array(), None);
    assert_eq!(ParamValue::Integer(4).as_i64(), Some(4));
    assert_eq!(ParamValue::Bool(true).as_bool(), Some(true));
    assert_eq!(ParamValue::String("x".into()).as_str(), Some("x"));
}

#[test]
fn coercion_to_declared_type() {
    use ParamValue as P;
    assert_eq!(P::Integer(1).coerce_to(&P::Double(0.0)), Ok(P::Double(1.0)));
    assert_eq!(
        P::IntegerArray(vec![1]).coerce_to(&P::DoubleArray(vec![])),
        Ok(P::DoubleArray(vec![1.0]))
    );
    assert_eq!(
        P::DoubleArray(vec![]).coerce_to(&P::StringArray(vec!["a".into()])),
        Ok(P::StringArray(vec![]))
    );
    assert_eq!(
        P::String("Yes".into()).coerce_to(&P::Bool(false)),
        Ok(P::Bool(true))
    );
    assert_eq!(
        P::String("off".into()).coerce_to(&P::Bool(true)),
        Ok(P::Bool(false))
    );
    assert_eq!(
        P::Double(2.0).coerce_to(&P::Double(0.0)),
        Ok(P::Double(2.0))
    );
    let e = P::Double(1.5).coerce_to(&P::Integer(0)).unwrap_err();
    assert!(e.contains("integer") && e.contains("double"), "{e}");
    assert!(P::String("maybe".into()).coerce_to(&P::Bool(true)).is_err());
    assert!(P::DoubleArray(vec![1.0])
        .coerce_to(&P::Double(0.0))
        .is_err());
}

#[test]
fn display_round_trips() {
    use ParamValue as P;
    for v in [
        P::Bool(true),
        P::Integer(-7),
        P::Double(1.0),
        P::Double(1e-5),
        P::Double(123456789.125),
        P::Double(f64::NEG_INFINITY),
        P::Double(1e300),
        P::String("true".into()),
        P::String("3".into()),
        P::String("a \"q\" \\ b: c # d".into()),
        P::String("".into()),
        P::BoolArray(vec![false, true]),
        P::IntegerArray(vec![1, -2]),
        P::DoubleArray(vec![1.0, 0.1, 1e8]),
        P::StringArray(vec!["joint1".into(), "1".into(), "a, b".into()]),
    ] {
        let text = v.to_string();
        assert_eq!(ParamValue::parse_value(&text), Ok(v.clone()), "{text}");
    }
    assert!(matches!(ParamValue::parse_value(".nan"), Ok(P::Double(d)) if d.is_nan()));
    assert_eq!(P::Double(f64::NAN).to_string(), ".nan");
}

#[test]
fn ros2_client_conversions() {
    use ParamValue as P;
    for v in [
        P::Bool(true),
        P::Integer(3),
        P::Double(0.5),
        P::String("s".into()),
        P::BoolArray(vec![true]),
        P::IntegerArray(vec![1]),
        P::DoubleArray(vec![2.0]),
        P::StringArray(vec!["a".into()]),
    ] {
        let r: ParameterValue = to_parameter_value(v.clone());
        assert_eq!(from_parameter_value(r), Ok(v));
    }
    assert_eq!(
        to_parameter_value(P::Double(0.5)),
        ParameterValue::Double(0.5)
    );
    assert!(from_parameter_value(ParameterValue::NotSet).is_err());
    assert!(from_parameter_value(ParameterValue::ByteArray(vec![1])).is_err());
}

#[test]
fn default_namespace() {
    let f = file("/arm/ctl:\n  ros__parameters:\n    a: 1\n");
    let a = parse_ns(
        &args(&["--ros-args", "--params-file", &path(&f)]),
        "ctl",
        "/arm",
    )
    .unwrap();
    assert_eq!(a.fully_qualified_name(), "/arm/ctl");
    assert_eq!(a.param("a"), Some(&ParamValue::Integer(1)));
    assert_eq!(a.remap_topic("x"), "/arm/x");
    let a = parse_ns(&args(&["--ros-args", "-r", "__ns:=/b"]), "ctl", "/arm").unwrap();
    assert_eq!(a.fully_qualified_name(), "/b/ctl");
    assert!(matches!(
        parse_ns(&[], "ctl", "arm"),
        Err(RosArgsError::InvalidNamespace(_))
    ));
}

#[test]
fn params_file_names_may_hold_slashes() {
    // rclcpp's QoS overrides, as a launch setup sharing one file across nodes writes them.
    let f = file(
        "/**:\n  ros__parameters:\n    qos_overrides:\n      /joint_states:\n        \
         subscription:\n          reliability: best_effort\n          depth: 5\n\
         ctl:\n  ros__parameters:\n    sigma_s: 0.001\n",
    );
    let a = p(&["--ros-args", "--params-file", &path(&f)]);
    assert_eq!(
        a.param("qos_overrides./joint_states.subscription.reliability"),
        Some(&ParamValue::String("best_effort".into()))
    );
    assert_eq!(
        a.param("qos_overrides./joint_states.subscription.depth"),
        Some(&ParamValue::Integer(5))
    );
    assert_eq!(a.param("sigma_s"), Some(&ParamValue::Double(0.001)));
    // After -p, rcl's lexer takes '/' inside a token, not at its start.
    let a = p(&["--ros-args", "-p", "a/b.c:=1"]);
    assert_eq!(a.param("a/b.c"), Some(&ParamValue::Integer(1)));
    assert!(matches!(
        err(&["--ros-args", "-p", "qos_overrides./x.depth:=1"]),
        RosArgsError::MalformedRule { .. }
    ));
}

#[test]
fn params_file_sections_apply_in_order_of_appearance() {
    // rclcpp merges every matching section in file order: the later one wins.
    let f = file(
        "/ctl:\n  ros__parameters:\n    a: node\n\
         /**:\n  ros__parameters:\n    a: wild\n    b: wild\n\
         ctl:\n  ros__parameters:\n    b: node again\n",
    );
    let a = p(&["--ros-args", "--params-file", &path(&f)]);
    assert_eq!(a.param("a"), Some(&ParamValue::String("wild".into())));
    assert_eq!(a.param("b"), Some(&ParamValue::String("node again".into())));
}

#[test]
fn null_words_after_p_are_strings() {
    let a = p(&["--ros-args", "-p", "x:=null", "-p", "y:=~"]);
    assert_eq!(a.param("x"), Some(&ParamValue::String("null".into())));
    assert_eq!(a.param("y"), Some(&ParamValue::String("~".into())));
}

#[test]
fn node_targeted_namespace_remap_uses_the_remapped_name() {
    // rclcpp remaps the name first, then the namespace with the new name.
    let a = p(&[
        "--ros-args",
        "-r",
        "mine:__ns:=/arm",
        "-r",
        "ctl:__ns:=/default_name",
        "-r",
        "__node:=mine",
    ]);
    assert_eq!(a.effective_node_name(), "mine");
    assert_eq!(a.effective_namespace(), "/arm");
}

#[test]
fn a_command_line_splits_at_its_first_ros_args() {
    let (own, ros) = split_at_ros_args(args(&[
        "tool",
        "bag.mcap",
        "--ros-args",
        "-p",
        "a:=1",
        "--ros-args",
    ]));
    assert_eq!(own, args(&["tool", "bag.mcap"]));
    assert_eq!(ros, args(&["--ros-args", "-p", "a:=1", "--ros-args"]));
    let (own, ros) = split_at_ros_args(args(&["tool", "--rate-hz", "0"]));
    assert_eq!(own, args(&["tool", "--rate-hz", "0"]));
    assert!(ros.is_empty());
}
