//! The plant library's boundary: limiter, disturbance, parameter validation.

#![allow(clippy::unwrap_used)] // tests: a failed unwrap is a failed test

use arm_plant_sim::disturbance::{Disturbance, DisturbanceParams};
use arm_plant_sim::{ArmPlant, PlantError, PlantParams, VoltageLimiter};
use nalgebra::Vector2;

#[test]
fn limiter_clips_and_zeroes_non_finite_commands() {
    let l = VoltageLimiter::new(40.0);
    let (v, info) = l.apply(&Vector2::new(55.0, -12.0));
    assert_eq!(v, Vector2::new(40.0, -12.0));
    assert_eq!(info.saturated, [true, false]);
    let (v, info) = l.apply(&Vector2::new(f64::NAN, f64::NEG_INFINITY));
    assert_eq!(v, Vector2::zeros());
    assert_eq!(info.non_finite, [true, true]);
}

#[test]
fn plant_never_applies_more_than_the_limit() {
    let mut a = ArmPlant::new(PlantParams::default()).unwrap();
    let mut b = a.clone();
    a.advance(&Vector2::new(1e9, -1e9)).unwrap();
    b.advance(&Vector2::new(40.0, -40.0)).unwrap();
    assert_eq!(a.state(), b.state());
    let mut c = ArmPlant::new(PlantParams::default()).unwrap();
    let mut d = c.clone();
    c.advance(&Vector2::new(f64::NAN, f64::NAN)).unwrap();
    d.advance(&Vector2::zeros()).unwrap();
    assert_eq!(c.state(), d.state());
}

#[test]
fn disturbance_is_bounded_piecewise_constant_and_seeded() {
    let params = DisturbanceParams::default();
    let mut a = Disturbance::new(params);
    let mut b = Disturbance::new(params);
    let mut c = Disturbance::new(DisturbanceParams { seed: 1, ..params });
    let mut values = Vec::new();
    let mut differs = false;
    for k in 0..40_000 {
        let t = k as f64 * 1e-3;
        let (va, vb, vc) = (a.at(t), b.at(t), c.at(t));
        assert_eq!(va, vb);
        differs |= va != vc;
        assert!(va.amax() <= 4.0);
        if values.last() != Some(&va) {
            values.push(va);
        }
    }
    assert!(differs, "another seed gives another sequence");
    assert_eq!(values.len(), 20, "a new value every 2 s over 40 s");
    // values are spread over the range, not stuck near 0
    assert!(values.iter().any(|v| v.amax() > 2.0));
}

type Mutation = Box<dyn Fn(&mut PlantParams)>;

#[test]
fn invalid_parameters_are_refused_with_their_name() {
    let cases: Vec<(&str, Mutation)> = vec![
        (
            "motor.resistance_ohm",
            Box::new(|p| p.motor.resistance_ohm[0] = -1.0),
        ),
        (
            "motor.inductance_h",
            Box::new(|p| p.motor.inductance_h[1] = 0.0),
        ),
        ("link.mass_kg", Box::new(|p| p.link.mass_kg[0] = f64::NAN)),
        (
            "motor.rotor_inertia",
            Box::new(|p| p.motor.rotor_inertia[0] = 0.0),
        ),
        ("sigma_s", Box::new(|p| p.sigma_s = 0.0)),
        (
            "voltage_limit_v",
            Box::new(|p| p.voltage_limit_v = f64::INFINITY),
        ),
        (
            "integrator.substeps",
            Box::new(|p| p.integrator.substeps = 0),
        ),
        (
            "integrator.steps_per_time_constant",
            Box::new(|p| p.integrator.steps_per_time_constant = 0.0),
        ),
        (
            "integrator.steps_per_time_constant",
            Box::new(|p| p.integrator.steps_per_time_constant = f64::NAN),
        ),
        (
            // L/R = 6 ns: 500,000 RK4 steps per σ, refused rather than run for hours.
            "integrator.steps_per_time_constant",
            Box::new(|p| p.motor.inductance_h[0] = 1e-8),
        ),
        (
            "initial.positions_rad",
            Box::new(|p| p.initial.positions_rad = Some([f64::NAN, 0.0])),
        ),
    ];
    for (name, mutate) in cases {
        let mut p = PlantParams::default();
        mutate(&mut p);
        match ArmPlant::new(p) {
            Err(PlantError::InvalidParameter { name: got, .. }) => assert_eq!(got, name),
            other => panic!("{name}: expected a refusal, got {other:?}"),
        }
    }
    let mut p = PlantParams::default();
    p.initial.end_point_m = Some([3.0, 0.0]);
    assert!(matches!(
        ArmPlant::new(p),
        Err(PlantError::Unreachable { .. })
    ));
}
