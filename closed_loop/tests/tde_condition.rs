//! The classical time-delay-estimation condition, checked against the runs it would explain.
#![allow(clippy::unwrap_used)]

use closed_loop::offline;
use closed_loop::tde_condition::{input_gain_ratio, tde_margin};
use nalgebra::Vector2;

fn with_rotor_inertia_scale(k: f64, inductance_h: f64) -> offline::Scenario {
    let mut s = offline::scenario("paper-sim1").unwrap().with_duration(20.0);
    s.controller
        .nominal
        .rotor_inertia
        .iter_mut()
        .for_each(|j| *j *= k);
    s.plant.motor.inductance_h = [inductance_h; 2];
    s
}

#[test]
fn the_input_gain_ratio_is_the_motor_share_of_the_joint_inertia() {
    // Without the arm, G = Ĝ exactly (the 95 % factors cancel in r̂K̂/(Ĵ_m R̂)).
    let mut s = offline::scenario("paper-sim1").unwrap();
    s.plant.link.mass_kg = [1e-12; 2];
    s.plant.link.inertia_kgm2 = [1e-12; 2];
    let rho = input_gain_ratio(&s, &Vector2::new(0.0, 0.3)).unwrap();
    assert!((rho - nalgebra::Matrix2::identity()).amax() < 1e-9, "{rho}");
    // With it, joint 1 sees J_m/r² = 2.33 kg·m² of its 2.33 + D11 = 26.6 at q2 = 0.
    let s = offline::scenario("paper-sim1").unwrap();
    let m = tde_margin(&s).unwrap();
    assert!(
        m.rho_eigenvalue_min > 0.05 && m.rho_eigenvalue_max < 0.5,
        "{m:?}"
    );
    assert!(m.holds(), "{m:?}");
}

fn rms_step_max(s: &offline::Scenario) -> f64 {
    let r = offline::run(s, |_| {}).unwrap();
    r.rms_voltage_step_v.iter().fold(0.0, |a, b| a.max(*b))
}

#[test]
fn the_condition_marks_the_edge_of_the_lag_aware_law_not_of_the_paper_s() {
    // ρ's largest eigenvalue is 0.31 at the paper's nominal model, so the condition
    // (ρ < 2) holds up to a rotor-inertia scale of 6.45: at 3.16 and 5.62, not at 10.
    for (k, holds) in [(3.16, true), (5.62, true), (10.0, false)] {
        let m = tde_margin(&with_rotor_inertia_scale(k, 0.001)).unwrap();
        assert_eq!(m.holds(), holds, "scale {k}: {m:?}");
    }
    // Told the armature's lag, RODR at the paper's L = 1 mH holds just inside the condition's
    // edge (6.45) and chatters just outside it (docs/STUDIES.md, tde_edge.yaml), over 40 s.
    let told = |k: f64| {
        with_rotor_inertia_scale(k, 0.001)
            .with_duration(40.0)
            .with_lag_model(closed_loop::LagModel::Armature, 0.0)
    };
    assert!(tde_margin(&told(6.0)).unwrap().holds());
    assert!(!tde_margin(&told(6.5)).unwrap().holds());
    assert!(rms_step_max(&told(6.0)) < 1.0);
    assert!(rms_step_max(&told(6.4)) > 5.0);
    // The paper's RODR chatters already at 3.16, where the condition holds with margin: its
    // estimate is not what breaks there, the armature's lag it is not told is (at L = 0.1 mH the
    // same law holds at 3.16).
    assert!(rms_step_max(&with_rotor_inertia_scale(3.16, 0.001)) > 5.0);
    assert!(rms_step_max(&with_rotor_inertia_scale(3.16, 0.0001)) < 1.0);
}
