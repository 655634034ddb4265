//! The delay-aware time-delay estimate at the first sample after a (re)start: the period before
//! it saw 0 V over the actuation delay (the driver held 0 V before the first command), then V_0.
//! On a plant that is exactly the nominal model with that delay, the estimated lumped
//! uncertainty at sample 1 is zero.

#![allow(clippy::unwrap_used)] // tests: a failed unwrap is a failed test

use nalgebra::{Vector2, Vector4};
use rodr_controller::{ControllerParams, LqDesign, RodrController, Sample};

fn params() -> ControllerParams {
    let mut p = ControllerParams::default();
    p.actuation_delay_s = 0.6 * p.sigma_s;
    p.lq_design = LqDesign::DelayAugmented;
    p
}

/// The sample whose error against the path at `t_s` is `e` (E = x_d − x).
fn sample_with_error(t_s: f64, e: Vector4<f64>) -> Sample {
    // The path at t_s, from a fresh law's answer to any sample at t_s.
    let mut probe = RodrController::new(params()).unwrap();
    let d = probe
        .step(&Sample {
            t_s,
            q_rad: Vector2::zeros(),
            qdot_radps: Vector2::zeros(),
        })
        .unwrap()
        .desired;
    Sample {
        t_s,
        q_rad: Vector2::new(d.q_rad[0] - e[0], d.q_rad[1] - e[1]),
        qdot_radps: Vector2::new(d.qdot_radps[0] - e[2], d.qdot_radps[1] - e[3]),
    }
}

#[test]
fn the_first_period_after_a_start_is_booked_as_0_v_then_v0() {
    let p = params();
    let alpha = p.actuation_delay_s / p.sigma_s;
    let mut c = RodrController::new(p.clone()).unwrap();
    // Sample 0 a little off the path, so that V_0 is not small.
    let e0 = Vector4::new(0.01, -0.02, 0.05, 0.03);
    let s0 = sample_with_error(0.0, e0);
    let cmd0 = c.step(&s0).unwrap();
    assert!(cmd0.saturated == [false; 2], "{cmd0:?}");
    let model = *c.model();
    let v_d0 = model.desired_voltage(
        &cmd0.desired.q_rad,
        &cmd0.desired.qdot_radps,
        &cmd0.desired.qddot_radps2,
    );
    // The nominal model over [0, σ): 0 V for α σ, then V_0; in error coordinates U = V_d,0 − V.
    let u_true = (v_d0 - Vector2::zeros()) * alpha + (v_d0 - cmd0.voltage_v) * (1.0 - alpha);
    let e1 = model.a * e0 + model.b * u_true;
    let cmd1 = c.step(&sample_with_error(p.sigma_s, e1)).unwrap();
    let psi = cmd1.lumped_uncertainty_v;
    assert!(
        psi.norm() < 1e-9 * (1.0 + cmd0.voltage_v.norm()),
        "ψ̂ at sample 1 = {psi:?} V (V_0 = {:?}): the period before V_0 acted was booked wrong",
        cmd0.voltage_v
    );
    // And after a restart the same holds (the node commands 0 V while the state is stale).
    c.reset_memory();
    let s2 = sample_with_error(2.0 * p.sigma_s, e0);
    let cmd2 = c.step(&s2).unwrap();
    let v_d2 = model.desired_voltage(
        &cmd2.desired.q_rad,
        &cmd2.desired.qdot_radps,
        &cmd2.desired.qddot_radps2,
    );
    let u_true = v_d2 * alpha + (v_d2 - cmd2.voltage_v) * (1.0 - alpha);
    let cmd3 = c
        .step(&sample_with_error(
            3.0 * p.sigma_s,
            model.a * e0 + model.b * u_true,
        ))
        .unwrap();
    assert!(
        cmd3.lumped_uncertainty_v.norm() < 1e-9 * (1.0 + cmd2.voltage_v.norm()),
        "{:?}",
        cmd3.lumped_uncertainty_v
    );
}

/// RTOMNDR with its lag model (δ = rtomndr.lag_s/σ): the last period saw V_{k-2} over δσ and
/// V_{k-1} after it; both are booked against that period's V_d,k-1 (V_d,k-1 − V_{k-2}, as RODR
/// does), and before the first command the driver held 0 V. On a plant that is exactly the
/// law's own model of k−1 with that lag, the estimate is zero at every step.
#[test]
fn rtomndr_books_the_older_command_against_the_last_periods_desired_voltage() {
    use rodr_controller::rtomndr::{RtomndrController, VariantModel};
    use rodr_controller::{ControlLaw, ControllerKind};
    let p = ControllerParams {
        controller: ControllerKind::Rtomndr,
        rtomndr_lag_s: 0.00045,
        ..ControllerParams::default()
    };
    let delta = p.rtomndr_lag_s / p.sigma_s;
    assert!(delta > 0.0);
    let mut c = RtomndrController::new(p.clone()).unwrap();
    let mut e = Vector4::zeros();
    let mut v_older = Vector2::zeros();
    for k in 0..4 {
        let s = sample_with_error(k as f64 * p.sigma_s, e);
        let cmd = ControlLaw::step(&mut c, &s).unwrap();
        assert!(cmd.saturated == [false; 2], "k {k}: {cmd:?}");
        if k > 0 {
            let psi = cmd.lumped_uncertainty_v;
            assert!(psi.norm() < 1e-9, "k {k}: ψ̂ = {psi:?} V");
        }
        let m = VariantModel::at(&p, &s.q_rad).unwrap();
        let v_d = m.desired_voltage(&cmd.desired);
        let u_true = (v_d - v_older) * delta + (v_d - cmd.voltage_v) * (1.0 - delta);
        e = m.a * e + m.b * u_true;
        v_older = cmd.voltage_v;
    }
}
