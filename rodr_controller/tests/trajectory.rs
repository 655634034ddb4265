//! Trajectories: the waypoint spline and run-time blends keep q_d, q̇_d, q̈_d continuous.

#![allow(clippy::unwrap_used)] // tests: a failed unwrap is a failed test

use rodr_controller::trajectory::{ReferenceGenerator, TrajectorySpec};
use rodr_controller::DesiredState;

fn waypoints() -> TrajectorySpec {
    TrajectorySpec::Waypoints {
        waypoints_rad: vec![0.0, 1.0, 0.8, 0.2, 1.2, -0.5, 0.4, -0.1, -0.3, 0.6],
        period_s: 10.0,
    }
}

/// Checks that q̇ and q̈ are the derivatives of q and q̇ by central differences, and that the
/// one-step changes are small (no jumps) around every t in `ts`.
fn assert_smooth(g: &mut ReferenceGenerator, ts: &[f64]) {
    let h = 1e-5;
    for &t in ts {
        let a: DesiredState = g.clone().sample(t - h);
        let b: DesiredState = g.clone().sample(t + h);
        let m = g.clone().sample(t);
        let dq = (b.q_rad - a.q_rad) / (2.0 * h);
        let dqd = (b.qdot_radps - a.qdot_radps) / (2.0 * h);
        assert!(
            (dq - m.qdot_radps).amax() < 1e-5,
            "q̇ at t = {t}: fd {dq} vs {}",
            m.qdot_radps
        );
        assert!(
            (dqd - m.qddot_radps2).amax() < 1e-3,
            "q̈ at t = {t}: fd {dqd} vs {}",
            m.qddot_radps2
        );
        assert!((b.q_rad - a.q_rad).amax() < 1e-3, "q jumps at {t}");
        assert!(
            (b.qdot_radps - a.qdot_radps).amax() < 1e-3,
            "q̇ jumps at {t}"
        );
        assert!(
            (b.qddot_radps2 - a.qddot_radps2).amax() < 1e-2,
            "q̈ jumps at {t}"
        );
    }
}

#[test]
fn harmonic_default_is_equation_57() {
    let mut g = ReferenceGenerator::new(TrajectorySpec::default()).unwrap();
    for t in [0.0, 1.3, 7.7, 19.9, 33.0] {
        let d = g.sample(t);
        let c = (0.1 * std::f64::consts::PI * t).cos();
        assert!((d.q_rad[0] - c).abs() < 1e-12 && (d.q_rad[1] - c).abs() < 1e-12);
    }
    assert_eq!(TrajectorySpec::default().period_s(), 20.0);
}

#[test]
fn waypoint_curve_passes_through_its_points_and_is_periodic_c2() {
    let spec = waypoints();
    let TrajectorySpec::Waypoints {
        waypoints_rad,
        period_s,
    } = &spec
    else {
        unreachable!()
    };
    let mut g = ReferenceGenerator::new(spec.clone()).unwrap();
    let n = waypoints_rad.len() / 2;
    for j in 0..n {
        let d = g.sample(j as f64 * period_s / n as f64);
        assert!(
            (d.q_rad[0] - waypoints_rad[2 * j]).abs() < 1e-12,
            "waypoint {j}"
        );
        assert!(
            (d.q_rad[1] - waypoints_rad[2 * j + 1]).abs() < 1e-12,
            "waypoint {j}"
        );
    }
    // periodic: one period later the same
    for t in [0.3, 4.1, 9.99] {
        let (a, b) = (g.sample(t), g.sample(t + period_s));
        assert!((a.q_rad - b.q_rad).amax() < 1e-12);
        assert!((a.qddot_radps2 - b.qddot_radps2).amax() < 1e-9);
    }
    // continuous q, q̇, q̈ at every knot and across the period boundary
    let knots: Vec<f64> = (0..=n)
        .map(|j| j as f64 * period_s / n as f64)
        .chain([2.0 * period_s])
        .collect();
    assert_smooth(&mut g, &knots);
}

#[test]
fn a_trajectory_change_blends_without_jumps() {
    let mut g = ReferenceGenerator::new(TrajectorySpec::default()).unwrap();
    let t_change = 3.7;
    let before = g.sample(t_change);
    g.set(
        TrajectorySpec::Harmonic {
            offset_rad: [0.2, -0.1],
            amplitude_rad: [0.5, 1.3],
            frequency_hz: [0.1, 0.07],
            phase_rad: [0.3, 0.0],
        },
        t_change,
        2.0,
    )
    .unwrap();
    assert!(g.is_blending());
    let at = g.clone().sample(t_change);
    assert!((at.q_rad - before.q_rad).amax() < 1e-12);
    assert!((at.qdot_radps - before.qdot_radps).amax() < 1e-12);
    assert!((at.qddot_radps2 - before.qddot_radps2).amax() < 1e-12);
    let ts: Vec<f64> = (0..=40).map(|i| t_change + 0.05 * i as f64).collect();
    assert_smooth(&mut g, &ts);
    // a second change in the middle of the blend blends again from where the reference is
    g.set(waypoints(), t_change + 1.0, 2.0).unwrap();
    let ts: Vec<f64> = (0..=60).map(|i| t_change + 0.9 + 0.05 * i as f64).collect();
    assert_smooth(&mut g, &ts);
    // after the blend the target is followed exactly, and the blend is gone
    let mut target = ReferenceGenerator::new(waypoints()).unwrap();
    let late = g.sample(t_change + 3.5);
    assert!(!g.is_blending());
    assert_eq!(late, target.sample(t_change + 3.5));
}

#[test]
fn invalid_trajectories_are_refused() {
    let bad = [
        TrajectorySpec::Waypoints {
            waypoints_rad: vec![0.0, 1.0, 0.5, 0.5],
            period_s: 10.0,
        },
        TrajectorySpec::Waypoints {
            waypoints_rad: vec![0.0, 1.0, 0.5, 0.5, 1.0],
            period_s: 10.0,
        },
        TrajectorySpec::Waypoints {
            waypoints_rad: vec![0.0; 6],
            period_s: 0.0,
        },
        TrajectorySpec::Waypoints {
            waypoints_rad: vec![0.0, f64::NAN, 0.0, 0.0, 1.0, 1.0],
            period_s: 5.0,
        },
        TrajectorySpec::Harmonic {
            offset_rad: [0.0; 2],
            amplitude_rad: [1.0, f64::INFINITY],
            frequency_hz: [0.05; 2],
            phase_rad: [0.0; 2],
        },
        TrajectorySpec::Harmonic {
            offset_rad: [0.0; 2],
            amplitude_rad: [1.0; 2],
            frequency_hz: [-0.05, 0.05],
            phase_rad: [0.0; 2],
        },
    ];
    for spec in bad {
        assert!(
            ReferenceGenerator::new(spec.clone()).is_err(),
            "{spec:?} accepted"
        );
    }
    let mut g = ReferenceGenerator::new(TrajectorySpec::default()).unwrap();
    assert!(g.set(TrajectorySpec::default(), 1.0, f64::NAN).is_err());
    assert!(
        !g.is_blending(),
        "a refused change leaves the reference alone"
    );
}

#[test]
fn changes_faster_than_the_blend_do_not_nest_without_bound() {
    let harmonic = |a: f64| TrajectorySpec::Harmonic {
        offset_rad: [0.0, 0.0],
        amplitude_rad: [a, a],
        frequency_hz: [0.05, 0.05],
        phase_rad: [0.0, 0.0],
    };
    // A change every 200 ms with a 2 s blend: finished blends collapse, about 10 stay nested.
    let mut g = ReferenceGenerator::new(harmonic(1.0)).unwrap();
    let mut deepest = 0;
    for i in 0..200 {
        let t = i as f64 * 0.2;
        g.set(harmonic(0.5 + 0.001 * i as f64), t, 2.0).unwrap();
        g.sample(t);
        deepest = deepest.max(g.blend_depth());
    }
    assert!((10..=11).contains(&deepest), "depth {deepest}");
    assert_smooth(&mut g, &[39.9, 40.5]);
    g.sample(50.0);
    assert_eq!(g.blend_depth(), 0, "every blend done and collapsed");
    // A change every millisecond: past MAX_BLEND_DEPTH blends under way, changes are refused
    // with a reason, and what is followed stays smooth.
    let mut g = ReferenceGenerator::new(harmonic(1.0)).unwrap();
    let mut refused = 0;
    for i in 0..100 {
        let t = i as f64 * 1e-3;
        match g.set(harmonic(0.5 + 0.001 * i as f64), t, 2.0) {
            Ok(()) => {}
            Err(e) => {
                assert!(e.to_string().contains("blends are still under way"), "{e}");
                refused += 1;
            }
        }
    }
    let max = rodr_controller::trajectory::MAX_BLEND_DEPTH;
    assert_eq!(g.blend_depth(), max);
    assert_eq!(refused, 100 - max);
    assert_smooth(&mut g, &[0.05, 0.5, 1.5]);
}
