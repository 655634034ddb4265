//! The law's step makes no heap allocation (DESIGN.md: static nalgebra types in the hot path),
//! whatever the trajectory and also while a trajectory change blends in. Counted on this
//! test's thread by `allocation-counter`'s global allocator.

#![allow(clippy::unwrap_used)] // tests: a failed unwrap is a failed test

use rodr_controller::{ControlLaw, ControllerParams, RodrController, Sample, TrajectorySpec};

/// Allocations made by `n` steps from sample `k0` on.
fn allocations_in_steps(ctl: &mut RodrController, k0: u64, n: u64) -> u64 {
    let info = allocation_counter::measure(|| {
        for k in k0..k0 + n {
            let t = k as f64 * 1e-3;
            let cmd = ctl
                .step(&Sample {
                    t_s: t,
                    q_rad: [t.cos() + 0.01, 1.0].into(),
                    qdot_radps: [0.1, 0.0].into(),
                })
                .unwrap();
            assert!(cmd.voltage_v.iter().all(|v| v.is_finite()));
        }
    });
    info.count_total
}

#[test]
fn a_step_allocates_nothing_for_either_trajectory_and_during_a_blend() {
    let mut ctl = RodrController::new(ControllerParams::default()).unwrap();
    // The Riccati recursion still running, then converged (it converges in about 12 s).
    assert_eq!(allocations_in_steps(&mut ctl, 0, 2_000), 0);
    assert_eq!(allocations_in_steps(&mut ctl, 2_000, 14_000), 0);
    assert!(ctl.riccati().is_converged());
    // A change to a waypoint curve: the change itself may allocate (outside the step), the
    // steps during and after its blend do not.
    let spec = TrajectorySpec::Waypoints {
        waypoints_rad: vec![0.0, 1.0, 0.5, 1.2, -0.3, 0.8, 0.2, 1.5],
        period_s: 10.0,
    };
    ctl.set_trajectory(spec, 16.0).unwrap();
    assert_eq!(allocations_in_steps(&mut ctl, 16_000, 4_000), 0);
}

#[test]
fn the_counter_sees_an_allocation() {
    // The check above could not fail if the counter counted nothing.
    let info = allocation_counter::measure(|| {
        let v: Vec<u64> = std::hint::black_box((0..100).collect());
        assert_eq!(v.len(), 100);
    });
    assert!(info.count_total > 0);
}
