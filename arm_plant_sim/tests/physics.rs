//! Physics checks of the simulated arm: properties of D and C, energy conservation in free motion,
//! the motor power balance of eq. (37)-(39).

#![allow(clippy::unwrap_used)] // tests: a failed unwrap is a failed test

use arm_plant_sim::arm_dynamics::{ArmDynamics, JointTrig, SERIES_STEP_MAX_RAD};
use arm_plant_sim::kinematics::{self, ElbowBranch};
use arm_plant_sim::{ArmPlant, PlantParams};
use nalgebra::{Matrix2, Vector2};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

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

/// The largest relative gap, over both motors, of eq. (39) after a 3 s powered run:
/// ∫v·I dt against ∫R·I² dt + ½L·I² + ∫K_b·θ̇_m·I dt, with I(0) = 0.
fn motor_power_balance_gap(steps_per_time_constant: f64) -> f64 {
    let mut params = PlantParams::default();
    params.disturbance.amplitude_v = 4.0;
    params.disturbance.hold_s = 0.25;
    params.integrator.steps_per_time_constant = steps_per_time_constant;
    let mut plant = ArmPlant::new(params).unwrap();
    for k in 0..3_000 {
        let t = k as f64 * 1e-3;
        let v = Vector2::new(12.0 * (3.0 * t).sin(), -8.0 * (5.0 * t).cos());
        plant.advance(&v).unwrap();
    }
    let e = plant.energy();
    let magnetic = plant.magnetic_energy_j();
    (0..2)
        .map(|i| {
            let lhs = e.electrical_in_j[i];
            let rhs = e.resistive_loss_j[i] + magnetic[i] + e.mechanical_j[i];
            assert!(lhs.abs() > 1.0, "motor {i} did work: {lhs} J");
            (lhs - rhs).abs() / lhs.abs().max(1.0)
        })
        .fold(0.0, f64::max)
}

#[test]
fn motor_power_balance_holds_along_a_powered_run() {
    // The default RK4 step (L/R / 3, 5 steps per σ) closes eq. (39) to a few 1e-6; four times
    // the steps close it about 4⁴ = 256 times better (RK4 is fourth order), so the gap left is
    // the integrator's, not a missing term.
    let default_gap = motor_power_balance_gap(3.0);
    let fine_gap = motor_power_balance_gap(12.0);
    println!("eq. (39) gap: {default_gap:e} (3 steps per L/R), {fine_gap:e} (12)");
    assert!(default_gap < 1e-5, "eq. (39) gap {default_gap}");
    assert!(
        fine_gap < default_gap / 50.0,
        "the gap {default_gap} fell only to {fine_gap} with 4x the steps"
    );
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

/// Eq. (56) written out as in the paper, each term with its own sin or cos.
fn eq56_direct(
    arm: &ArmDynamics,
    q: &Vector2<f64>,
    qdot: &Vector2<f64>,
) -> (Matrix2<f64>, Vector2<f64>, Vector2<f64>) {
    let [m1, m2] = arm.links.mass_kg;
    let [l1, _] = arm.links.length_m;
    let [lc1, lc2] = arm.links.com_m;
    let [i1, i2] = arm.links.inertia_kgm2;
    let g = arm.gravity_mps2;
    let d11 = m1 * lc1 * lc1 + m2 * (l1 * l1 + lc2 * lc2 + 2.0 * l1 * lc2 * q[1].cos()) + i1 + i2;
    let d12 = m2 * (lc2 * lc2 + l1 * lc2 * q[1].cos()) + i2;
    let d22 = m2 * lc2 * lc2 + i2;
    let c = Matrix2::new(
        -m2 * l1 * lc2 * qdot[1] * q[1].sin(),
        -m2 * l1 * lc2 * (qdot[0] + qdot[1]) * q[1].sin(),
        m2 * l1 * lc2 * qdot[0] * q[1].sin(),
        0.0,
    );
    let g2 = m2 * lc2 * g * (q[0] + q[1]).cos();
    let gravity = Vector2::new((m1 * lc1 + m2 * l1) * g * q[0].cos() + g2, g2);
    (Matrix2::new(d11, d12, d12, d22), c * qdot, gravity)
}

/// Largest relative difference of D, C·q̇, g from the direct eq. (56). Each term is measured
/// against its size at full trigonometric weight (|sin|, |cos| = 1), which C·q̇ and g reach
/// wherever sin q2 or cos q1, cos(q1 + q2) are not near 0.
fn eq56_relative_error(
    arm: &ArmDynamics,
    q: &Vector2<f64>,
    qdot: &Vector2<f64>,
    terms: (Matrix2<f64>, Vector2<f64>, Vector2<f64>),
) -> f64 {
    let [m1, m2] = arm.links.mass_kg;
    let [l1, _] = arm.links.length_m;
    let [lc1, lc2] = arm.links.com_m;
    let (d, cq, g) = eq56_direct(arm, q, qdot);
    let c_scale = m2 * l1 * lc2 * qdot.amax().powi(2) * 2.0;
    let g_scale = (m1 * lc1 + m2 * l1 + m2 * lc2) * arm.gravity_mps2;
    let rel_d = (terms.0 - d).amax() / d.amax();
    let rel_c = (terms.1 - cq).amax() / c_scale.max(f64::MIN_POSITIVE);
    let rel_g = (terms.2 - g).amax() / g_scale;
    rel_d.max(rel_c).max(rel_g)
}

fn random_state(rng: &mut ChaCha8Rng) -> (Vector2<f64>, Vector2<f64>) {
    let q = Vector2::new(rng.gen_range(-10.0..10.0), rng.gen_range(-10.0..10.0));
    let qdot = Vector2::new(rng.gen_range(-5.0..5.0), rng.gen_range(-5.0..5.0));
    (q, qdot)
}

#[test]
fn eq56_terms_from_one_sin_cos_per_angle_match_the_direct_evaluation() {
    let arm = arm();
    let mut rng = ChaCha8Rng::seed_from_u64(56);
    let mut worst = 0.0_f64;
    for _ in 0..20_000 {
        let (q, qdot) = random_state(&mut rng);
        worst = worst.max(eq56_relative_error(&arm, &q, &qdot, arm.terms(&q, &qdot)));
    }
    assert!(worst < 1e-12, "largest relative difference {worst:e}");
}

#[test]
fn eq56_terms_at_an_rk4_stage_step_match_the_direct_evaluation() {
    // The integrator's stages take the sines and cosines of q0 + δ from those of q0.
    let arm = arm();
    let eq56 = arm.eq56_terms();
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let mut worst = 0.0_f64;
    for n in 0..20_000 {
        let (q0, qdot) = random_state(&mut rng);
        // Mostly series steps (up to the limit, small ones as in RK4), some direct fallbacks.
        let reach = [1e-6, 1e-3, SERIES_STEP_MAX_RAD, 0.5][n % 4];
        let step = Vector2::new(rng.gen_range(-reach..reach), rng.gen_range(-reach..reach));
        let q = q0 + step;
        let trig = JointTrig::of(&q0).shifted(&q0, &q);
        worst = worst.max(eq56_relative_error(
            &arm,
            &q,
            &qdot,
            eq56.terms(&trig, &qdot),
        ));
    }
    assert!(worst < 1e-12, "largest relative difference {worst:e}");
}

#[test]
fn shifted_sines_and_cosines_match_sin_cos_of_the_angle() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let (mut worst, mut worst_sum) = (0.0_f64, 0.0_f64);
    for _ in 0..20_000 {
        let q0 = Vector2::new(rng.gen_range(-10.0..10.0), rng.gen_range(-10.0..10.0));
        let r = SERIES_STEP_MAX_RAD;
        let q = q0 + Vector2::new(rng.gen_range(-r..=r), rng.gen_range(-r..=r));
        let t = JointTrig::of(&q0).shifted(&q0, &q);
        let exact = [q[0].sin(), q[0].cos(), q[1].sin(), q[1].cos()];
        for (got, want) in [t.s1, t.c1, t.s2, t.c2].iter().zip(exact) {
            worst = worst.max((got - want).abs());
        }
        // sin, cos of the rounded sum q1 + q2 carry its rounding, up to ½ ulp of |q1 + q2|.
        let sum = q[0] + q[1];
        let (s12, c12) = t.sum();
        let sum_error = (s12 - sum.sin()).abs().max((c12 - sum.cos()).abs());
        worst_sum = worst_sum.max(sum_error - 0.5 * f64::EPSILON * sum.abs());
    }
    // |sin|, |cos| ≤ 1: a few units in the last place of 1.
    assert!(worst < 1e-15, "largest difference {worst:e}");
    assert!(
        worst_sum < 1e-15,
        "largest difference of the sums {worst_sum:e}"
    );
}

/// The state after `periods` periods of a powered open-loop run under `advance`.
fn powered_run(params: PlantParams, periods: usize) -> ArmPlant {
    let mut plant = ArmPlant::new(params).unwrap();
    for k in 0..periods {
        let t = k as f64 * params.sigma_s;
        let v = Vector2::new(12.0 * (3.0 * t).sin(), -8.0 * (5.0 * t).cos());
        plant.advance(&v).unwrap();
    }
    plant
}

#[test]
fn the_rk4_step_follows_the_armature_time_constant() {
    // L = 0.25 mH: L/R = 0.156 ms. A step fixed at σ/10 would be 0.5 ms at σ = 5 ms, where
    // RK4 is unstable on the armature pole (λh = 3.2 > 2.79); the step taken from L/R
    // (0.052 ms by default) stays accurate: the default agrees with 8× the steps to 1e-6.
    for sigma_s in [1e-3, 5e-3] {
        let mut params = PlantParams {
            sigma_s,
            ..PlantParams::default()
        };
        params.motor.inductance_h = [2.5e-4, 2.5e-4];
        let periods = (2.0 / sigma_s) as usize;
        let coarse = powered_run(params, periods).state();
        params.integrator.steps_per_time_constant = 24.0;
        let fine = powered_run(params, periods).state();
        for (a, b, what) in [
            (coarse.q_rad, fine.q_rad, "q"),
            (coarse.qdot_radps, fine.qdot_radps, "q̇"),
            (coarse.current_a, fine.current_a, "I_a"),
        ] {
            let gap = (a - b).amax() / b.amax().max(1.0);
            assert!(gap < 1e-6, "σ = {sigma_s}: {what} {a:?} vs {b:?}");
        }
    }
}

#[test]
fn a_command_that_does_not_change_within_the_period_is_integrated_as_one_piece() {
    // advance_delayed with V_{k-1} = V_k is a zero-order hold over the whole period: the same
    // RK4 steps, bit for bit, as advance; a command that changes mid-period splits it.
    let params = PlantParams::default();
    let mut held = ArmPlant::new(params).unwrap();
    let mut delayed = ArmPlant::new(params).unwrap();
    let mut changed = ArmPlant::new(params).unwrap();
    let v = Vector2::new(10.0, -5.0);
    for _ in 0..200 {
        held.advance(&v).unwrap();
        delayed.advance_delayed(&v, &v, 3).unwrap();
        changed
            .advance_delayed(&Vector2::new(9.0, -5.0), &v, 3)
            .unwrap();
    }
    assert_eq!(held.state(), delayed.state());
    assert_ne!(held.state(), changed.state());
}
