//! The laws behind the controller interface: RTOMNDR's deadbeat places every closed-loop pole
//! of its linear model at the origin; its step follows its equations (evaluated here
//! independently, with dynamic-size matrices and the paper's formulas); every law is built by
//! name and clones with its state; paper-sim3 behaves as section 6 says.

#![allow(clippy::unwrap_used)] // tests: a failed unwrap is a failed test

use closed_loop::offline;
use nalgebra::{DMatrix, DVector, Vector2};
use rodr_controller::rtomndr::{lagged_deadbeat_gain, VariantModel};
use rodr_controller::{build, ControllerKind, ControllerParams, Sample};

fn max_abs(m: &DMatrix<f64>) -> f64 {
    m.iter().fold(0.0, |a, x| a.max(x.abs()))
}

#[test]
fn the_deadbeat_gain_puts_every_pole_at_the_origin() {
    let p = ControllerParams::default();
    for q in [[0.0, 1.57], [1.0, 0.2], [-0.7, 2.9], [0.3, -1.2]] {
        let m = VariantModel::at(&p, &Vector2::from(q)).unwrap();
        let k = m.deadbeat_gain().unwrap();
        let closed = m.a - m.b * k;
        let sq = DMatrix::from_column_slice(4, 4, (closed * closed).as_slice());
        // Entries of A are O(1): (A − BK)² = 0 up to rounding.
        assert!(max_abs(&sq) < 1e-9, "q = {q:?}: (A-BK)^2 = {sq}");
        // The lag-aware variant: (Ā − B̄K)³ = 0 on z = [E; W_{k-1}].
        let delta = 0.45;
        let kz = lagged_deadbeat_gain(&m, delta).unwrap();
        let mut a = DMatrix::<f64>::zeros(6, 6);
        let mut b = DMatrix::<f64>::zeros(6, 2);
        for i in 0..4 {
            for j in 0..4 {
                a[(i, j)] = m.a[(i, j)];
            }
            for j in 0..2 {
                a[(i, 4 + j)] = delta * m.b[(i, j)];
                b[(i, j)] = (1.0 - delta) * m.b[(i, j)];
            }
        }
        b[(4, 0)] = 1.0;
        b[(5, 1)] = 1.0;
        let kz = DMatrix::from_column_slice(2, 6, kz.as_slice());
        let c = &a - &b * kz;
        let cube = &c * &c * &c;
        // The gain rows are O(1/σ²): zero relative to the size of the closed loop's entries.
        let scale = max_abs(&c).powi(3);
        assert!(
            max_abs(&cube) < 1e-12 * scale,
            "q = {q:?}: (Ā-B̄K)^3 = {cube}, scale {scale}"
        );
        // Not nilpotent of a lower order: the third power is needed.
        assert!(max_abs(&(&c * &c)) > 1e-6, "{c}");
    }
}

/// The paper's nominal model with D̂(q), written out: Ĵ(q) = R̂K̂⁻¹(Ĵ_m r̂⁻¹ + r̂D̂(q)),
/// B̂ = R̂K̂⁻¹B̂_m r̂⁻¹ + K̂_b r̂⁻¹, M = [0 I; 0 −Ĵ⁻¹B̂], N = [0; Ĵ⁻¹], A = I + σM, B = σN.
fn model_by_hand(
    p: &ControllerParams,
    q2: f64,
) -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
    let n = &p.nominal;
    let l = &p.rtomndr_links;
    let c2 = q2.cos();
    let d11 = l.mass_kg[0] * l.com_m[0].powi(2)
        + l.mass_kg[1]
            * (l.length_m[0].powi(2) + l.com_m[1].powi(2) + 2.0 * l.length_m[0] * l.com_m[1] * c2)
        + l.inertia_kgm2[0]
        + l.inertia_kgm2[1];
    let d12 =
        l.mass_kg[1] * (l.com_m[1].powi(2) + l.length_m[0] * l.com_m[1] * c2) + l.inertia_kgm2[1];
    let d22 = l.mass_kg[1] * l.com_m[1].powi(2) + l.inertia_kgm2[1];
    let d = DMatrix::from_row_slice(2, 2, &[d11, d12, d12, d22]);
    let diag = |f: &dyn Fn(usize) -> f64| DMatrix::from_diagonal(&DVector::from_fn(2, |i, _| f(i)));
    let rk = diag(&|i| n.resistance_ohm[i] / n.torque_constant[i]);
    let r = diag(&|i| n.gear_ratio[i]);
    let r_inv = diag(&|i| 1.0 / n.gear_ratio[i]);
    let jm = diag(&|i| n.rotor_inertia[i]);
    let bm = diag(&|i| n.rotor_damping[i]);
    let kb = diag(&|i| n.back_emf[i]);
    let j = &rk * (&jm * &r_inv + &r * &d);
    let bd = &rk * &bm * &r_inv + &kb * &r_inv;
    let j_inv = j.clone().try_inverse().unwrap();
    let mut a = DMatrix::<f64>::identity(4, 4);
    let mut b = DMatrix::<f64>::zeros(4, 2);
    let lower = -(&j_inv * &bd) * p.sigma_s;
    for i in 0..2 {
        a[(i, i + 2)] = p.sigma_s;
        for k in 0..2 {
            a[(2 + i, 2 + k)] += lower[(i, k)];
            b[(2 + i, k)] = p.sigma_s * j_inv[(i, k)];
        }
    }
    (j, bd, a, b)
}

/// E_{k-1}, U_{k-1}, A_{k-1}, B_{k-1}.
type Memory = (DVector<f64>, DVector<f64>, DMatrix<f64>, DMatrix<f64>);

#[test]
fn the_rtomndr_step_follows_its_equations() {
    let p = ControllerParams {
        controller: ControllerKind::Rtomndr,
        rtomndr_lag_s: 0.0,
        voltage_limit_v: 1e9, // no clip: the raw law is compared
        ..ControllerParams::default()
    };
    let mut law = build(p.clone()).unwrap();
    let samples = [
        Sample {
            t_s: 0.0,
            q_rad: [0.02, 1.5].into(),
            qdot_radps: [0.0, 0.1].into(),
        },
        Sample {
            t_s: 0.001,
            q_rad: [0.021, 1.5002].into(),
            qdot_radps: [0.3, 0.2].into(),
        },
    ];
    let mut memory: Option<Memory> = None;
    for s in &samples {
        let cmd = law.step(s).unwrap();
        let d = cmd.desired;
        let (j, bd, a, b) = model_by_hand(&p, s.q_rad[1]);
        let e = DVector::from_vec(vec![
            d.q_rad[0] - s.q_rad[0],
            d.q_rad[1] - s.q_rad[1],
            d.qdot_radps[0] - s.qdot_radps[0],
            d.qdot_radps[1] - s.qdot_radps[1],
        ]);
        // eq. (14): V_d = N⁺(Ẋ_d − M X_d), by the pseudo-inverse of N.
        let mut n_mat = DMatrix::<f64>::zeros(4, 2);
        let j_inv = j.clone().try_inverse().unwrap();
        let m_lower = -(&j_inv * &bd);
        for i in 0..2 {
            for k in 0..2 {
                n_mat[(2 + i, k)] = j_inv[(i, k)];
            }
        }
        let x_d = DVector::from_vec(vec![
            d.q_rad[0],
            d.q_rad[1],
            d.qdot_radps[0],
            d.qdot_radps[1],
        ]);
        let xdot_d = DVector::from_vec(vec![
            d.qdot_radps[0],
            d.qdot_radps[1],
            d.qddot_radps2[0],
            d.qddot_radps2[1],
        ]);
        let mut m_mat = DMatrix::<f64>::zeros(4, 4);
        m_mat[(0, 2)] = 1.0;
        m_mat[(1, 3)] = 1.0;
        for i in 0..2 {
            for k in 0..2 {
                m_mat[(2 + i, 2 + k)] = m_lower[(i, k)];
            }
        }
        let v_d = n_mat.clone().pseudo_inverse(1e-15).unwrap() * (xdot_d - &m_mat * &x_d);
        // eq. (24) with the model of k−1, by the pseudo-inverse of B_{k-1}.
        let psi = match &memory {
            None => DVector::zeros(2),
            Some((e_prev, u_prev, a_prev, b_prev)) => {
                b_prev.clone().pseudo_inverse(1e-18).unwrap()
                    * (&e - a_prev * e_prev - b_prev * u_prev)
            }
        };
        // Deadbeat: [U_k; U_{k+1}] = −[AB, B]⁺ A² E_k, first block.
        let mut g = DMatrix::<f64>::zeros(4, 4);
        let ab = &a * &b;
        for i in 0..4 {
            for k in 0..2 {
                g[(i, k)] = ab[(i, k)];
                g[(i, 2 + k)] = b[(i, k)];
            }
        }
        let plan = -(g.pseudo_inverse(1e-18).unwrap() * &a * &a * &e);
        let u = DVector::from_vec(vec![plan[0] - psi[0], plan[1] - psi[1]]);
        let v = &v_d - &u;
        for i in 0..2 {
            let tol = 1e-7 * v[i].abs().max(1.0);
            assert!(
                (cmd.voltage_v[i] - v[i]).abs() < tol,
                "t {}: {} vs {}",
                s.t_s,
                cmd.voltage_v,
                v
            );
            assert!((cmd.lumped_uncertainty_v[i] - psi[i]).abs() < 1e-6 * psi[i].abs().max(1.0));
        }
        memory = Some((e, u, a, b));
    }
}

#[test]
fn each_law_is_built_by_name_and_a_clone_carries_its_state() {
    for kind in ControllerKind::ALL {
        assert_eq!(ControllerKind::parse(kind.name()).unwrap(), kind);
        let mut law = build(ControllerParams {
            controller: kind,
            ..ControllerParams::default()
        })
        .unwrap();
        assert_eq!(law.kind(), kind);
        let s = |t: f64| Sample {
            t_s: t,
            q_rad: [0.1, 1.4].into(),
            qdot_radps: [0.0, 0.0].into(),
        };
        law.step(&s(0.0)).unwrap();
        let mut copy = law.clone();
        let a = law.step(&s(0.001)).unwrap();
        let b = copy.step(&s(0.001)).unwrap();
        assert_eq!(a, b, "{kind:?}");
        assert_eq!(copy.samples(), 2);
    }
    let e = ControllerKind::parse("lqr").unwrap_err().to_string();
    assert!(e.contains("controller") && e.contains("rtomndr"), "{e}");
}

#[test]
fn paper_sim3_converges_within_about_a_second_and_then_behaves() {
    // Section 6: "the norm of tracking errors is vanished well after 1S and comes under the
    // 3.2e-4 m at the end"; "the control efforts jump to the maximum values when starting, then
    // behave well under the permitted values".
    // The lag-aware reconstruction (docs/RTOMNDR.md), its lag by the armature rule.
    let bare = offline::scenario("paper-sim3").unwrap();
    assert_eq!(bare.controller.controller, ControllerKind::Rtomndr);
    let s = bare
        .clone()
        .with_lag_model(closed_loop::LagModel::Armature, 0.0);
    let r = offline::run(&s, |_| {}).unwrap();
    let settle = r.settle_time_s.unwrap();
    assert!(settle < 1.5, "{settle}");
    assert!(r.max_error_norm_last_period_m < 3.2e-4, "{r:?}");
    assert!(r.max_abs_voltage_v.iter().all(|v| *v >= 39.9), "{r:?}");
    assert!(r.saturated_samples_after_1s < 100, "{r:?}");
    assert!(r.rms_voltage_step_v.iter().all(|v| *v < 2.0), "{r:?}");
    // The paper-faithful reconstruction (no lag known, the scenario's own) chatters at the
    // limit: docs/RTOMNDR.md.
    assert_eq!(bare.controller.rtomndr_lag_s, 0.0);
    let r = offline::run(&bare, |_| {}).unwrap();
    assert!(r.rms_voltage_step_v.iter().all(|v| *v > 10.0), "{r:?}");
    assert!(r.saturated_samples_after_1s > 10_000, "{r:?}");
}

#[test]
fn the_pd_baseline_never_reaches_the_tube_on_paper_sim1() {
    let mut s = offline::scenario("paper-sim1").unwrap();
    s.controller.controller = ControllerKind::Pd;
    let r = offline::run(&s, |_| {}).unwrap();
    assert_eq!(r.controller, "pd");
    assert!(r.settle_time_s.is_none(), "{r:?}");
    assert!(r.max_error_norm_last_period_m > 1e-2, "{r:?}");
}

fn harmonic(amplitude: f64, frequency_hz: f64) -> rodr_controller::TrajectorySpec {
    rodr_controller::TrajectorySpec::Harmonic {
        offset_rad: [0.0, 0.0],
        amplitude_rad: [amplitude, 1.0],
        frequency_hz: [frequency_hz, 0.05],
        phase_rad: [0.0, 0.0],
    }
}

#[test]
fn trajectories_a_sampled_law_cannot_follow_are_refused_by_name() {
    let with = |trajectory| ControllerParams {
        trajectory,
        ..ControllerParams::default()
    };
    // The paper's path passes; so do the limits' defaults with it.
    assert!(with(harmonic(1.0, 0.05)).validate().is_ok());
    // 1000 Hz at σ = 1 ms (accepted over rclpy before): above the 500 Hz Nyquist limit.
    let e = with(harmonic(1.0, 1000.0))
        .validate()
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("trajectory.frequency_hz") && e.contains("500"),
        "{e}"
    );
    assert!(with(harmonic(1.0, 500.0)).validate().is_err());
    assert!(with(harmonic(1.0, 499.0)).validate().is_ok());
    // An amplitude of 100 rad leaves the joint limits.
    let e = with(harmonic(100.0, 0.05))
        .validate()
        .unwrap_err()
        .to_string();
    assert!(e.contains("joint limits") && e.contains("q1"), "{e}");
    // Waypoints: a spline that overshoots past a limit between points is caught too.
    // Every waypoint of q1 is within ±2 rad; between the two 2 rad points the curve bulges above.
    let mut p = with(rodr_controller::TrajectorySpec::Waypoints {
        waypoints_rad: vec![0.0, 0.0, 2.0, 0.0, 2.0, 0.0, 0.0, 0.0, -2.0, 0.0, -2.0, 0.0],
        period_s: 6.0,
    });
    p.joint_limits.lower_rad = [-2.001, -1.0];
    p.joint_limits.upper_rad = [2.001, 1.0];
    let e = p.validate().unwrap_err().to_string();
    assert!(e.contains("joint limits") && e.contains("q1"), "{e}");
    p.joint_limits.lower_rad = [-3.0, -1.0];
    p.joint_limits.upper_rad = [3.0, 1.0];
    assert!(p.validate().is_ok());
    // Waypoints closer than 2σ in time.
    let e = with(rodr_controller::TrajectorySpec::Waypoints {
        waypoints_rad: vec![0.0, 0.0, 0.5, 0.0, 0.0, 0.0, -0.5, 0.0],
        period_s: 0.004,
    })
    .validate()
    .unwrap_err()
    .to_string();
    assert!(e.contains("trajectory.period_s"), "{e}");
    // Limits themselves are checked.
    let mut p = ControllerParams::default();
    p.joint_limits.lower_rad = [1.0, -1.0];
    p.joint_limits.upper_rad = [0.5, 1.0];
    let e = p.validate().unwrap_err().to_string();
    assert!(e.contains("joint_limits.lower_rad"), "{e}");
}

#[test]
fn a_trajectory_whose_nominal_voltage_exceeds_the_limit_is_warned_with_the_figure() {
    // The paper's path needs well under 40 V of the nominal model: no warning.
    let p = ControllerParams::default();
    let built = p.trajectory.build().unwrap();
    assert_eq!(p.nominal_voltage_warning(&built), None);
    // 1 rad at 2 Hz on joint 1: q̈ up to (2π·2)² ≈ 158 rad/s² — far above what 40 V gives.
    let fast = ControllerParams {
        trajectory: harmonic(1.0, 2.0),
        ..ControllerParams::default()
    };
    assert!(
        fast.validate().is_ok(),
        "followable, only too fast for the motors"
    );
    let w = fast
        .nominal_voltage_warning(&fast.trajectory.build().unwrap())
        .unwrap();
    assert!(
        w.contains("joint 1 needs up to") && w.contains("40 V"),
        "{w}"
    );
    assert!(!w.contains("joint 2"), "{w}");
}

#[test]
fn rtomndr_lag_bounds_sigma_for_rtomndr_only() {
    // σ = 0.4 ms is below a lag of 0.45 ms: fine for the laws that have no lag.
    for kind in [ControllerKind::Rodr, ControllerKind::Pd] {
        let p = ControllerParams {
            controller: kind,
            sigma_s: 0.0004,
            rtomndr_lag_s: 0.00045,
            ..ControllerParams::default()
        };
        assert!(p.validate().is_ok(), "{kind:?}: {:?}", p.validate());
        assert!(build(p).is_ok());
    }
    let p = ControllerParams {
        controller: ControllerKind::Rtomndr,
        sigma_s: 0.0004,
        rtomndr_lag_s: 0.00045,
        ..ControllerParams::default()
    };
    let e = p.validate().unwrap_err().to_string();
    assert!(e.contains("rtomndr.lag_s"), "{e}");
    // A negative or NaN lag is refused whatever the law.
    let p = ControllerParams {
        rtomndr_lag_s: f64::NAN,
        ..ControllerParams::default()
    };
    assert!(p
        .validate()
        .unwrap_err()
        .to_string()
        .contains("rtomndr.lag_s"));
}
