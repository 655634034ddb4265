//! The nodes' command lines: `--help`, and bad `--ros-args` giving a clear error and a non-zero
//! exit before any DDS participant exists.

#![allow(clippy::unwrap_used)] // tests: a failed unwrap is a failed test

use test_support::nodes as support;

use std::process::Command;
use support::bin;

fn run(program: &str, args: &[&str]) -> (i32, String, String) {
    let out = Command::new(bin(program)).args(args).output().unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn help_explains_topics_and_parameters() {
    for program in ["rodr_controller", "arm_plant_sim"] {
        let (code, out, _) = run(program, &["--help"]);
        assert_eq!(code, 0);
        for word in [
            "/joint_states",
            "/motor_voltages",
            "use_sim_time",
            "sigma_s",
            "ROS_DOMAIN_ID",
        ] {
            assert!(out.contains(word), "{program} --help lacks {word}");
        }
    }
}

#[test]
fn bad_ros_args_are_refused_with_a_reason_and_status_2() {
    let dir = std::env::temp_dir().join(format!("rodr-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad_yaml = dir.join("bad.yaml");
    std::fs::write(&bad_yaml, "rodr_controller: [unclosed\n").unwrap();
    let wrong_shape = dir.join("shape.yaml");
    std::fs::write(&wrong_shape, "rodr_controller:\n  sigma_s: 0.001\n").unwrap();
    let bad_value = dir.join("value.yaml");
    std::fs::write(
        &bad_value,
        "/**:\n  ros__parameters:\n    voltage_limit_v: -5.0\n",
    )
    .unwrap();
    let cases: Vec<(Vec<String>, &str)> = vec![
        (vec!["--ros-args".into(), "--bogus".into()], "--bogus"),
        // Outside --ros-args: a misspelt subcommand or flag must not start a node.
        (
            vec!["study".into(), "--help".into()],
            "unknown argument `study`",
        ),
        (vec!["--bogus".into()], "unknown argument `--bogus`"),
        (
            vec!["--ros-args".into(), "-p".into(), "sigma_s".into()],
            "sigma_s",
        ),
        (
            vec!["--ros-args".into(), "-p".into(), "sigma_s:=abc".into()],
            "sigma_s",
        ),
        (
            vec!["--ros-args".into(), "-p".into(), "sigma_s:=0.0".into()],
            "sigma_s",
        ),
        (
            vec![
                "--ros-args".into(),
                "-p".into(),
                "no_such_param:=1.0".into(),
            ],
            "no_such_param",
        ),
        (
            vec!["--ros-args".into(), "-p".into(), "lq.r_diag:=[1.0]".into()],
            "lq.r_diag",
        ),
        (
            vec!["--ros-args".into(), "-p".into(), "joint_names:=[a]".into()],
            "joint_names",
        ),
        (
            vec![
                "--ros-args".into(),
                "--params-file".into(),
                "/nonexistent/params.yaml".into(),
            ],
            "params.yaml",
        ),
        (
            vec![
                "--ros-args".into(),
                "--params-file".into(),
                bad_yaml.display().to_string(),
            ],
            "bad.yaml",
        ),
        (
            vec![
                "--ros-args".into(),
                "--params-file".into(),
                wrong_shape.display().to_string(),
            ],
            "ros__parameters",
        ),
        (
            vec![
                "--ros-args".into(),
                "--params-file".into(),
                bad_value.display().to_string(),
            ],
            "voltage_limit_v",
        ),
        (
            vec!["--ros-args".into(), "-r".into(), "joint_states".into()],
            "joint_states",
        ),
    ];
    for (args, needle) in cases {
        let a: Vec<&str> = args.iter().map(String::as_str).collect();
        let (code, _, err) = run("rodr_controller", &a);
        assert_eq!(code, 2, "{args:?}: status {code}, stderr {err}");
        assert!(
            err.contains(needle),
            "{args:?}: the error should name `{needle}`: {err}"
        );
    }
    let (code, _, err) = run(
        "arm_plant_sim",
        &["--ros-args", "-p", "initial.end_point_m:=[3.0, 0.0]"],
    );
    assert_eq!(code, 2);
    assert!(err.contains("out of reach"), "{err}");
    let (code, _, err) = run(
        "arm_plant_sim",
        &["--ros-args", "-p", "motor.inductance_h:=[0.0, 0.001]"],
    );
    assert_eq!(code, 2);
    assert!(err.contains("motor.inductance_h"), "{err}");
}
