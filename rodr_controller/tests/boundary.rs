//! The controller library's boundary: bad samples and parameters give typed errors, never a panic,
//! and the command is always finite and within the limit.

#![allow(clippy::unwrap_used)] // tests: a failed unwrap is a failed test

use nalgebra::Vector2;
use rodr_controller::{ControlLaw, ControllerError, ControllerParams, RodrController, Sample};

fn sample(t_s: f64, q: [f64; 2], qd: [f64; 2]) -> Sample {
    Sample {
        t_s,
        q_rad: q.into(),
        qdot_radps: qd.into(),
    }
}

#[test]
fn non_finite_samples_are_refused_and_leave_the_state_untouched() {
    let mut c = RodrController::new(ControllerParams::default()).unwrap();
    let mut reference = c.clone();
    let good = sample(0.0, [0.0, 1.5], [0.0, 0.0]);
    for bad in [
        sample(0.0, [f64::NAN, 0.0], [0.0, 0.0]),
        sample(0.0, [0.0, 0.0], [f64::INFINITY, 0.0]),
        sample(f64::NAN, [0.0, 0.0], [0.0, 0.0]),
    ] {
        assert!(matches!(
            c.step(&bad),
            Err(ControllerError::NonFiniteSample { .. })
        ));
    }
    assert_eq!(c.samples(), 0);
    assert_eq!(c.step(&good).unwrap(), reference.step(&good).unwrap());
    // time must move forward
    assert!(matches!(
        c.step(&good),
        Err(ControllerError::TimeWentBackwards { .. })
    ));
    assert!(matches!(
        c.step(&sample(-1.0, [0.0; 2], [0.0; 2])),
        Err(ControllerError::TimeWentBackwards { .. })
    ));
    let next = sample(0.001, [0.0, 1.5], [0.0, 0.0]);
    assert_eq!(c.step(&next).unwrap(), reference.step(&next).unwrap());
}

#[test]
fn inputs_of_the_wrong_size_are_refused() {
    let mut c = RodrController::new(ControllerParams::default()).unwrap();
    assert!(matches!(
        c.step_slices(0.0, &[0.0], &[0.0, 0.0]),
        Err(ControllerError::WrongSize {
            what: "position",
            got: 1,
            ..
        })
    ));
    assert!(matches!(
        c.step_slices(0.0, &[0.0, 0.0], &[0.0, 0.0, 0.0]),
        Err(ControllerError::WrongSize {
            what: "velocity",
            got: 3,
            ..
        })
    ));
    assert!(c.step_slices(0.0, &[0.0, 0.0], &[0.0, 0.0]).is_ok());
}

type Mutation = Box<dyn Fn(&mut ControllerParams)>;

#[test]
fn invalid_parameters_are_refused_with_their_ros_name() {
    let cases: Vec<(&str, Mutation)> = vec![
        ("sigma_s", Box::new(|p| p.sigma_s = 0.0)),
        ("sigma_s", Box::new(|p| p.sigma_s = -0.001)),
        ("lq.q_diag", Box::new(|p| p.lq.q_diag[2] = -1.0)),
        ("lq.q_diag", Box::new(|p| p.lq.q_diag[0] = 0.0)),
        ("lq.r_diag", Box::new(|p| p.lq.r_diag[1] = f64::NAN)),
        ("voltage_limit_v", Box::new(|p| p.voltage_limit_v = 0.0)),
        (
            "joint_names",
            Box::new(|p| p.joint_names = vec!["a".into()]),
        ),
        (
            "joint_names",
            Box::new(|p| p.joint_names = vec!["a".into(), "a".into()]),
        ),
        (
            "nominal.resistance_ohm",
            Box::new(|p| p.nominal.resistance_ohm[0] = 0.0),
        ),
        (
            "nominal.rotor_inertia",
            Box::new(|p| p.nominal.rotor_inertia[1] = -2e-4),
        ),
        (
            "nominal.rotor_damping",
            Box::new(|p| p.nominal.rotor_damping[1] = -1.0),
        ),
        (
            "nominal.gear_ratio",
            Box::new(|p| p.nominal.gear_ratio[1] = f64::INFINITY),
        ),
        ("trajectory.blend_s", Box::new(|p| p.blend_s = -1.0)),
        ("state_timeout_s", Box::new(|p| p.state_timeout_s = 0.0)),
        (
            "actuation_delay_s",
            Box::new(|p| p.actuation_delay_s = 0.002),
        ),
        (
            "actuation_delay_s",
            Box::new(|p| p.actuation_delay_s = -1e-4),
        ),
    ];
    for (name, mutate) in cases {
        let mut p = ControllerParams::default();
        mutate(&mut p);
        match RodrController::new(p) {
            Err(ControllerError::InvalidParameter { name: got, reason }) => {
                assert_eq!(got, name);
                assert!(!reason.is_empty());
            }
            other => panic!("{name}: expected a refusal, got {other:?}"),
        }
    }
}

#[test]
fn the_command_is_always_finite_and_within_the_limit() {
    // A deterministic stream of wild but finite states: the voltage never leaves ±40 V.
    let mut c = RodrController::new(ControllerParams::default()).unwrap();
    let mut x: u64 = 0x9e37_79b9_7f4a_7c15;
    let mut next = || {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        (x as f64 / u64::MAX as f64) * 2.0 - 1.0
    };
    for k in 0..20_000u64 {
        let scale = [1.0, 1e3, 1e12, 1e300][(k % 4) as usize];
        let s = sample(
            k as f64 * 1e-3,
            [next() * scale, next() * scale],
            [next() * scale, next() * scale],
        );
        let cmd = c.step(&s).unwrap();
        for v in cmd.voltage_v.iter() {
            assert!(v.is_finite() && v.abs() <= 40.0, "k = {k}: {v}");
        }
    }
    let clipped = rodr_controller::command::clip(&Vector2::new(f64::NAN, -1e9), 40.0);
    assert_eq!(clipped.0, Vector2::new(0.0, -40.0));
}

#[test]
fn an_overflow_in_the_memory_is_forgotten_not_latched() {
    for feedback in [
        rodr_controller::UncertaintyFeedback::Applied,
        rodr_controller::UncertaintyFeedback::Unclipped,
    ] {
        let params = ControllerParams {
            uncertainty_feedback: feedback,
            ..ControllerParams::default()
        };
        let mut c = RodrController::new(params.clone()).unwrap();
        let mut fresh = RodrController::new(params).unwrap();
        c.step(&sample(0.0, [1e308, -1e308], [1e308, 1e308]))
            .unwrap();
        c.step(&sample(0.001, [1e308, -1e308], [-1e308, 1e308]))
            .unwrap();
        // Normal states again: the controller answers like one that restarts from them.
        let a = c.step(&sample(0.002, [1.0, 1.0], [0.0, 0.0])).unwrap();
        let b = fresh.step(&sample(0.002, [1.0, 1.0], [0.0, 0.0])).unwrap();
        assert!(a.voltage_v.iter().all(|v| v.is_finite()));
        assert!(a.voltage_v.amax() > 0.0, "{feedback:?}: latched at 0 V");
        assert_eq!(a.voltage_v, b.voltage_v, "{feedback:?}");
    }
}
