//! The paper's Simulations 1 and 2 in the offline closed loop at σ = 1 ms.

#![allow(clippy::unwrap_used)] // tests: a failed unwrap is a failed test

use closed_loop::offline::{self, Scenario};
use rodr_controller::{ControllerKind, UncertaintyFeedback};

fn voltages(s: &Scenario) -> (Vec<[f64; 2]>, closed_loop::run_summary::RunSummary) {
    let mut v = Vec::new();
    let summary = offline::run(s, |r| {
        assert!(r.voltage_v.iter().all(|x| x.is_finite() && x.abs() <= 40.0));
        assert!(r
            .q_rad
            .iter()
            .chain(r.qdot_radps.iter())
            .all(|x| x.is_finite()));
        v.push([r.voltage_v[0], r.voltage_v[1]]);
    })
    .unwrap();
    (v, summary)
}

#[test]
fn simulation_1_settles_and_tracks_to_a_few_tenths_of_a_millimetre() {
    let s = offline::scenario("paper-sim1").unwrap();
    let (_, sum) = voltages(&s);
    assert_eq!(sum.samples, 40_000);
    let settle = sum.settle_time_s.expect("settles");
    assert!(settle > 1.0 && settle < 10.0, "settle {settle} s");
    assert!(
        sum.max_error_norm_last_period_m < 5e-4,
        "{}",
        sum.max_error_norm_last_period_m
    );
    assert!(
        sum.final_error_norm_m < 2.26e-4,
        "{}",
        sum.final_error_norm_m
    );
    assert!(sum.max_abs_voltage_v.iter().all(|v| *v <= 40.0 && *v > 1.0));
    assert_eq!(sum.non_finite_samples, 0);

    let quiet = offline::scenario("paper-sim1")
        .unwrap()
        .without_disturbance();
    let (_, q) = voltages(&quiet);
    assert!(!q.disturbance);
    assert!(q.max_error_norm_last_period_m < 0.5 * sum.max_error_norm_last_period_m);
    assert!(q.rms_voltage_step_v[0] < sum.rms_voltage_step_v[0]);
}

#[test]
fn simulation_2_keeps_the_error_small_from_zero_initial_error() {
    let s = offline::scenario("paper-sim2").unwrap();
    let (_, sum) = voltages(&s);
    assert!(
        sum.max_abs_error_x_after_10s_m < 5e-4,
        "{}",
        sum.max_abs_error_x_after_10s_m
    );
    assert!(
        sum.max_abs_error_y_after_10s_m < 5e-4,
        "{}",
        sum.max_abs_error_y_after_10s_m
    );
    assert!(
        sum.max_error_norm_m < 1e-3,
        "never leaves the path: {}",
        sum.max_error_norm_m
    );
    let (_, q) = voltages(
        &offline::scenario("paper-sim2")
            .unwrap()
            .without_disturbance(),
    );
    assert!(q.max_abs_error_x_after_10s_m < sum.max_abs_error_x_after_10s_m);
    assert!(q.max_abs_error_y_after_10s_m < sum.max_abs_error_y_after_10s_m);
}

#[test]
fn same_seed_is_bit_identical_and_other_seeds_differ() {
    let s = offline::scenario("paper-sim1").unwrap().with_duration(10.0);
    let (a, _) = voltages(&s);
    let (b, _) = voltages(&s);
    assert_eq!(a.len(), 10_000);
    assert!(a
        .iter()
        .zip(&b)
        .all(|(x, y)| x[0].to_bits() == y[0].to_bits() && x[1].to_bits() == y[1].to_bits()));
    let (c, _) = voltages(&s.clone().with_seed(7));
    assert_ne!(a, c);
}

#[test]
fn the_applied_voltage_is_what_the_time_delay_estimate_feeds_back() {
    // A large initial error against a 26 V limiter saturates motor 1 at the start (tracking itself
    // needs about 23.5 V). Feeding back the applied U_{k-1} (V_d − V after the clip) keeps the
    // estimate of eq. (24) honest. Feeding back the unclipped U_{k-1} books the clipped part as
    // "uncertainty" and winds the loop up: twice the saturated samples, and motor 2, which never
    // needed more than about 13 V, is driven to the limit as well.
    let mut applied = offline::scenario("paper-sim1").unwrap();
    applied.controller.voltage_limit_v = 26.0;
    applied.plant.voltage_limit_v = 26.0;
    applied.plant.initial.positions_rad = Some([-1.0, 2.5]);
    let mut unclipped = applied.clone();
    unclipped.controller.uncertainty_feedback = UncertaintyFeedback::Unclipped;
    let (_, a) = voltages(&applied);
    let (_, u) = voltages(&unclipped);
    assert!(a.saturated_samples > 0, "the scenario must saturate");
    assert!(a.max_abs_voltage_v.iter().all(|v| *v <= 26.0));
    assert!(
        a.settle_time_s.is_some_and(|t| t < 10.0),
        "{:?}",
        a.settle_time_s
    );
    assert!(a.max_error_norm_last_period_m < 5e-4);
    assert!(
        u.saturated_samples as f64 > 1.5 * a.saturated_samples as f64,
        "{} vs {}",
        u.saturated_samples,
        a.saturated_samples
    );
    assert!(a.max_abs_voltage_v[1] < 20.0 && u.max_abs_voltage_v[1] >= 26.0);
}

#[test]
fn a_known_actuation_delay_is_compensated_in_the_time_delay_estimate() {
    // DESIGN.md: the paper's law loses stability between 150 and 200 µs of sample-to-actuation
    // delay (a limit cycle of centimetres at 430 µs), because eq. (24) assumes U_{k-1} acted over
    // the whole last period. Booking the period as V_{k-2} over d and V_{k-1} over σ − d restores
    // the lockstep figures.
    // 0.43 ms is on the input grid of 100 substeps per σ (10 µs), not on the default σ/10.
    let mut delayed = offline::scenario("paper-sim1")
        .unwrap()
        .with_actuation_delay(0.00043);
    delayed.plant.integrator.substeps = 100;
    let (_, plain) = voltages(&delayed);
    assert!(
        plain.max_error_norm_last_period_m > 1e-2,
        "{}",
        plain.max_error_norm_last_period_m
    );
    let mut compensated = delayed.clone();
    compensated.controller.actuation_delay_s = 0.00043;
    let (_, comp) = voltages(&compensated);
    assert!(
        comp.settle_time_s.is_some_and(|t| t < 10.0),
        "{:?}",
        comp.settle_time_s
    );
    assert!(
        comp.max_error_norm_last_period_m < 5e-4,
        "{}",
        comp.max_error_norm_last_period_m
    );
    assert_eq!(comp.saturated_samples, 0);
}

#[test]
fn the_controller_computes_equation_34() {
    // An independent evaluation of the law along a closed-loop run: V_d from eq. (14), E from
    // eq. (16), B U_k = −(I + B K_k) E_k + A E_{k−1} + B U_{k−1} (eq. 34) solved by an SVD
    // pseudo-inverse, V = V_d − U (eq. 17), with U_0 = 0 and U_{k−1} the applied one.
    use nalgebra::{Matrix4, Vector2, Vector4};
    use rodr_controller::nominal_model::NominalModel;
    use rodr_controller::riccati_gain::RiccatiGain;
    use rodr_controller::trajectory::ReferenceGenerator;
    let s = offline::scenario("paper-sim1").unwrap().with_duration(3.0);
    let mut rows = Vec::new();
    offline::run(&s, |r| rows.push(*r)).unwrap();
    let p = &s.controller;
    let model = NominalModel::new(&p.nominal, p.sigma_s).unwrap();
    // M and N of eq. (12) from the nominal motor values, entry by entry.
    for i in 0..2 {
        let n = &p.nominal;
        let b = n.gear_ratio[i] * n.torque_constant[i] / (n.rotor_inertia[i] * n.resistance_ohm[i]);
        let a = n.rotor_damping[i] / n.rotor_inertia[i]
            + n.torque_constant[i] * n.back_emf[i] / (n.rotor_inertia[i] * n.resistance_ohm[i]);
        assert!((model.n[(2 + i, i)] - b).abs() < 1e-12 * b);
        assert!((model.m[(2 + i, 2 + i)] + a).abs() < 1e-12 * a);
        assert_eq!(model.m[(i, 2 + i)], 1.0);
    }
    let b_pinv = model.b.pseudo_inverse(1e-15).unwrap();
    let n_pinv = model.n.pseudo_inverse(1e-15).unwrap();
    let mut gain = RiccatiGain::new(model.a, model.b, p.lq.q_diag, p.lq.r_diag).unwrap();
    let mut reference = ReferenceGenerator::new(p.trajectory.clone()).unwrap();
    let (mut e_prev, mut u_prev) = (Vector4::zeros(), Vector2::zeros());
    let mut worst = 0.0_f64;
    for (k, r) in rows.iter().enumerate() {
        let d = reference.sample(r.t_s);
        let x_d = Vector4::new(d.q_rad[0], d.q_rad[1], d.qdot_radps[0], d.qdot_radps[1]);
        let xdot_d = Vector4::new(
            d.qdot_radps[0],
            d.qdot_radps[1],
            d.qddot_radps2[0],
            d.qddot_radps2[1],
        );
        let v_d = n_pinv * (xdot_d - model.m * x_d);
        let x = Vector4::new(r.q_rad[0], r.q_rad[1], r.qdot_radps[0], r.qdot_radps[1]);
        let e = x_d - x;
        let k_k = *gain.advance();
        let u = if k == 0 {
            Vector2::zeros()
        } else {
            b_pinv
                * (-(Matrix4::identity() + model.b * k_k) * e + model.a * e_prev + model.b * u_prev)
        };
        let v = v_d - u;
        assert!(v.amax() < 40.0, "no clipping in this stretch");
        worst = worst.max((v - r.voltage_v).amax() / v.amax().max(1.0));
        e_prev = e;
        u_prev = v_d - r.voltage_v;
    }
    assert!(
        worst < 1e-9,
        "controller differs from eq. (34) by {worst} (relative)"
    );
}

#[test]
fn the_rk4_step_from_the_armature_time_constant_keeps_every_summary_figure_within_0_1_percent() {
    // The plant's default RK4 step is L/R / 3 (5 steps per σ = 1 ms); 6.25 steps per L/R is
    // 0.1 ms, the fixed σ/10 step the plant took before. Every figure of Simulations 1-3 and
    // of the PD baseline stays within 0.1 % of that finer integration, except RTOMNDR's
    // saturation counts and RMS voltage steps: those move as much between σ/10 and σ/20 steps
    // (1003 → 1001 saturated samples, 0.66 → 0.42 V), so they depend on rounding in its
    // chattering start, not on the step.
    for (name, law) in [
        ("paper-sim1", None),
        ("paper-sim2", None),
        ("paper-sim1", Some(ControllerKind::Pd)),
        ("paper-sim3", None),
    ] {
        let mut s = offline::scenario(name).unwrap();
        if let Some(law) = law {
            s.controller.controller = law;
        }
        if name == "paper-sim3" {
            // The lag-aware RTOMNDR: the paper-faithful one chatters at the limit all run long.
            s = s.with_lag_model(closed_loop::LagModel::Armature, 0.0);
        }
        let coarse = voltages(&s).1;
        s.plant.integrator.steps_per_time_constant = 6.25;
        let fine = voltages(&s).1;
        let mut figures = vec![
            (
                "final_error_norm_m",
                coarse.final_error_norm_m,
                fine.final_error_norm_m,
            ),
            (
                "max_error_norm_last_period_m",
                coarse.max_error_norm_last_period_m,
                fine.max_error_norm_last_period_m,
            ),
            (
                "max_error_norm_m",
                coarse.max_error_norm_m,
                fine.max_error_norm_m,
            ),
            (
                "max_abs_error_x_after_10s_m",
                coarse.max_abs_error_x_after_10s_m,
                fine.max_abs_error_x_after_10s_m,
            ),
            (
                "max_abs_error_y_after_10s_m",
                coarse.max_abs_error_y_after_10s_m,
                fine.max_abs_error_y_after_10s_m,
            ),
            (
                "settle_time_s",
                coarse.settle_time_s.unwrap_or(-1.0),
                fine.settle_time_s.unwrap_or(-1.0),
            ),
        ];
        for i in 0..2 {
            figures.push((
                "max_abs_voltage_v",
                coarse.max_abs_voltage_v[i],
                fine.max_abs_voltage_v[i],
            ));
        }
        let rtomndr = name == "paper-sim3";
        if !rtomndr {
            for i in 0..2 {
                figures.push((
                    "rms_voltage_step_v",
                    coarse.rms_voltage_step_v[i],
                    fine.rms_voltage_step_v[i],
                ));
            }
            assert_eq!(coarse.saturated_samples, fine.saturated_samples, "{name}");
        }
        for (what, a, b) in figures {
            // Below 0.1 nm (RTOMNDR's deadbeat final error, 1.8e-11 m) a length is rounding
            // noise: σ/10 and σ/20 steps differ there by 0.1 % too.
            let floor = if what.ends_with("_m") { 1e-10 } else { 0.0 };
            assert!(
                (a - b).abs() <= (1e-3 * b.abs()).max(floor),
                "{name} {law:?}: {what} {a} vs {b} with σ/10 steps"
            );
        }
    }
}
