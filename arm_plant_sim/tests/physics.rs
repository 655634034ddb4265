//! Physics checks of the simulated arm: properties of D and C, energy conservation in free motion,
//! the motor power balance of eq. (37)-(39).

#![allow(clippy::unwrap_used)] // tests: a failed unwrap is a failed test

use arm_plant_sim::arm_dynamics::ArmDynamics;
use arm_plant_sim::kinematics::{self, ElbowBranch};
use arm_plant_sim::{ArmPlant, PlantParams};
use nalgebra::Vector2;

fn arm() -> ArmDynamics {
    let p = PlantParams::default();
    ArmDynamics {
        links: p.link,
        gravity_mps2: p.gravity_mps2,
    }
}

fn grid() -> impl Iterator<Item = Vector2<f64>> {
    (0..25).flat_map(|i| {
        (0..25).map(move |j| Vector2::new(-3.1 + 0.26 * i as f64, -3.1 + 0.26 * j as f64))
    })
}

#[test]
fn inertia_is_symmetric_positive_definite_over_a_grid() {
    let arm = arm();
    for q in grid() {
        let d = arm.inertia(&q);
        assert_eq!(d[(0, 1)], d[(1, 0)], "D({q:?}) not symmetric");
        let ev = d.symmetric_eigenvalues();
        assert!(ev.min() > 0.0, "D({q:?}) eigenvalues {ev:?}");
    }
}

#[test]
fn d_dot_minus_two_c_is_skew_symmetric() {
    let arm = arm();
    for q in grid() {
        for qdot in [
            Vector2::new(0.7, -1.3),
            Vector2::new(-2.0, 0.4),
            Vector2::new(1.1, 1.9),
        ] {
            let dd = arm.inertia_rate(&q, &qdot);
            // Ḋ checked against a central finite difference of D along q̇.
            let h = 1e-6;
            let fd = (arm.inertia(&(q + qdot * h)) - arm.inertia(&(q - qdot * h))) / (2.0 * h);
            assert!((dd - fd).amax() < 1e-6, "Ḋ wrong at {q:?}");
            let s = dd - arm.coriolis(&q, &qdot) * 2.0;
            assert!(
                (s + s.transpose()).amax() < 1e-12,
                "Ḋ − 2C not skew at {q:?}: {s}"
            );
        }
    }
}

#[test]
fn gravity_is_the_gradient_of_the_potential() {
    let arm = arm();
    for q in grid() {
        let h = 1e-6;
        let dv = Vector2::new(
            (arm.potential_energy(&(q + Vector2::new(h, 0.0)))
                - arm.potential_energy(&(q - Vector2::new(h, 0.0))))
                / (2.0 * h),
            (arm.potential_energy(&(q + Vector2::new(0.0, h)))
                - arm.potential_energy(&(q - Vector2::new(0.0, h))))
                / (2.0 * h),
        );
        assert!((dv - arm.gravity(&q)).amax() < 1e-5);
    }
}

#[test]
fn free_motion_without_damping_conserves_mechanical_energy() {
    let mut params = PlantParams::default();
    params.motor.rotor_damping = [0.0, 0.0];
    params.disturbance.amplitude_v = 0.0;
    params.initial.positions_rad = Some([0.3, -0.8]);
    params.initial.velocities_radps = [0.5, -1.0];
    let mut plant = ArmPlant::new(params).unwrap();
    plant.set_electrical_open(true);
    let e0 = plant.mechanical_energy_j();
    let mut max_drift = 0.0_f64;
    let mut moved = 0.0_f64;
    let q0 = plant.state().q_rad;
    for _ in 0..10_000 {
        plant.advance(&Vector2::new(30.0, -30.0)).unwrap(); // no effect: circuits open
        max_drift = max_drift.max((plant.mechanical_energy_j() - e0).abs());
        moved = moved.max((plant.state().q_rad - q0).amax());
        assert_eq!(plant.state().current_a, Vector2::zeros());
    }
    assert!(
        moved > 1.0,
        "the arm should swing freely under gravity (moved {moved} rad)"
    );
    let scale = e0.abs().max(1.0);
    assert!(
        max_drift / scale < 1e-9,
        "energy drift {max_drift} J of {e0} J"
    );
}

#[test]
fn damping_dissipates_energy_in_free_motion() {
    let mut params = PlantParams::default();
    params.disturbance.amplitude_v = 0.0;
    params.initial.positions_rad = Some([0.3, -0.8]);
    let mut plant = ArmPlant::new(params).unwrap();
    plant.set_electrical_open(true);
    let mut prev = plant.mechanical_energy_j();
    for _ in 0..5_000 {
        plant.advance(&Vector2::zeros()).unwrap();
        let e = plant.mechanical_energy_j();
        assert!(e <= prev + 1e-9, "energy rose from {prev} to {e}");
        prev = e;
    }
}

#[test]
fn motor_power_balance_holds_along_a_powered_run() {
    // eq. (39): ∫v·I dt = ∫R·I² dt + ½L·I² + ∫K_b·θ̇_m·I dt, with I(0) = 0.
    let mut params = PlantParams::default();
    params.disturbance.amplitude_v = 4.0;
    params.disturbance.hold_s = 0.25;
    let mut plant = ArmPlant::new(params).unwrap();
    for k in 0..3_000 {
        let t = k as f64 * 1e-3;
        let v = Vector2::new(12.0 * (3.0 * t).sin(), -8.0 * (5.0 * t).cos());
        plant.advance(&v).unwrap();
    }
    let e = plant.energy();
    let magnetic = plant.magnetic_energy_j();
    for i in 0..2 {
        let lhs = e.electrical_in_j[i];
        let rhs = e.resistive_loss_j[i] + magnetic[i] + e.mechanical_j[i];
        assert!(lhs.abs() > 1.0, "motor {i} did work: {lhs} J");
        assert!(
            (lhs - rhs).abs() < 1e-6 * lhs.abs().max(1.0),
            "motor {i}: {lhs} vs {rhs}"
        );
    }
}

#[test]
fn kinematics_round_trip_on_both_branches() {
    let l = [1.0, 1.0];
    let q = kinematics::inverse(l, &Vector2::new(1.0, 1.0), ElbowBranch::Q2Positive).unwrap();
    assert!(
        (q - Vector2::new(0.0, std::f64::consts::FRAC_PI_2)).amax() < 1e-12,
        "{q}"
    );
    for branch in [ElbowBranch::Q2Positive, ElbowBranch::Q2Negative] {
        for p in [
            Vector2::new(0.3, 1.2),
            Vector2::new(-1.5, 0.2),
            Vector2::new(0.1242, 1.7508),
        ] {
            let q = kinematics::inverse(l, &p, branch).unwrap();
            assert!((kinematics::forward(l, &q) - p).amax() < 1e-12);
            match branch {
                ElbowBranch::Q2Positive => assert!(q[1] >= 0.0),
                ElbowBranch::Q2Negative => assert!(q[1] <= 0.0),
            }
        }
    }
    assert!(kinematics::inverse(l, &Vector2::new(2.5, 0.0), ElbowBranch::Q2Positive).is_err());
    assert!(kinematics::inverse(l, &Vector2::new(f64::NAN, 0.0), ElbowBranch::Q2Positive).is_err());
    assert!(
        kinematics::inverse([1.0, 0.5], &Vector2::new(0.1, 0.1), ElbowBranch::Q2Positive).is_err()
    );
}

#[test]
fn simulation_1_starts_at_the_papers_initial_point() {
    let plant = ArmPlant::new(PlantParams::default()).unwrap();
    assert!((plant.end_point_m() - Vector2::new(1.0, 1.0)).amax() < 1e-12);
    assert!((plant.state().q_rad - Vector2::new(0.0, std::f64::consts::FRAC_PI_2)).amax() < 1e-12);
}

#[test]
fn combined_terms_equal_the_separate_ones() {
    let arm = arm();
    for q in grid() {
        let qdot = Vector2::new(0.3 * q[0], -0.7 * q[1]);
        let (d, cq, g) = arm.terms(&q, &qdot);
        assert!((d - arm.inertia(&q)).amax() < 1e-12);
        assert!((cq - arm.coriolis(&q, &qdot) * qdot).amax() < 1e-12);
        assert!((g - arm.gravity(&q)).amax() < 1e-12);
    }
}
