//! The excitation and its analysis against the simulated arm stepped in lockstep by an emulated
//! driver of each contract (the plant's own integrator, 100 substeps per σ so a delay resolves
//! to 10 µs), the paper's ±4 V disturbance on.

use arm_plant_sim::{ArmPlant, PlantParams};
use driver_check::contract::Mode;
use driver_check::excited::{analyse, joint_response, Excited, NominalJoint};
use driver_check::exciter::{ExciteSettings, Exciter, Phase};
use driver_check::Verdict;
use nalgebra::Vector2;

const SIGMA: f64 = 0.001;
const SUBSTEPS: u32 = 100;

/// The emulated driver's watchdog: 0 V after this many samples without a command.
const WATCHDOG_SAMPLES: usize = 100;

#[derive(Clone, Copy)]
enum Driver {
    Fixed(f64),
    NextTick,
    OnArrival,
    /// On arrival plus a wait that wanders from command to command over [0, 0.9σ] (a driver
    /// whose loop wakes late, as Python's under load).
    Wandering,
}

/// The check's command reaches the driver this long after the sample (plus its wait), s.
fn latency_s(k: usize) -> f64 {
    0.00012 + 0.00003 * ((k * 7919) % 5) as f64
}

/// The [`Driver::Wandering`] driver's extra wait before command k acts, s.
fn wander_s(k: usize) -> f64 {
    0.9 * SIGMA * ((k * 104_729) % 17) as f64 / 16.0
}

fn acts_after_s(driver: Driver, arrival_s: f64, k: usize) -> f64 {
    match driver {
        Driver::Fixed(d) => d.max(arrival_s),
        Driver::NextTick => SIGMA,
        Driver::OnArrival => arrival_s,
        Driver::Wandering => (arrival_s + wander_s(k)).min(SIGMA),
    }
}

/// How the emulated driver and the check's host behave.
struct Setup {
    driver: Driver,
    /// 0 V after this many samples without a command.
    watchdog: Option<usize>,
    /// From this sample on the driver applies the voltages reversed (0: wired reversed).
    reversed_from: Option<usize>,
    /// The check answers no sample k with `skipped(k)` (its host was late: the sample was
    /// superseded before it read it); the driver holds the command before.
    skipped: fn(usize) -> bool,
    /// The driver names joint 1's state joint 2 and the other way round (its `name` swapped);
    /// it applies the commands as sent.
    swapped: bool,
    /// The driver reports the velocity × this (57.3: deg/s; −1: sign flipped).
    velocity_scale: f64,
    /// The check runs the limits test (`--test-limits`).
    test_limits: bool,
    /// The driver keeps the previous voltage for a NaN entry (the contract: 0 V, which the
    /// plant's own limiter does).
    nan_holds: bool,
}

impl Setup {
    fn of(driver: Driver) -> Self {
        Setup {
            driver,
            watchdog: Some(WATCHDOG_SAMPLES),
            reversed_from: None,
            skipped: |_| false,
            swapped: false,
            velocity_scale: 1.0,
            test_limits: false,
            nan_holds: false,
        }
    }
}

fn run_full(setup: &Setup, change: impl Fn(&mut PlantParams)) -> Exciter {
    let mut params = PlantParams::default();
    change(&mut params);
    params.integrator.substeps = SUBSTEPS;
    let mut plant = match ArmPlant::new(params) {
        Ok(p) => p,
        Err(e) => panic!("plant: {e}"),
    };
    let mut settings = ExciteSettings::new(SIGMA, 10.0);
    settings.voltage_limit_v = 40.0;
    settings.test_limits = setup.test_limits;
    let mut ex = Exciter::new(settings);
    let mut before = Vector2::zeros();
    let mut silent = 0;
    for k in 0..20_000 {
        let s = plant.state();
        let step = if (setup.skipped)(k) {
            None
        } else {
            let (mut q, mut qdot): ([f64; 2], [f64; 2]) = (s.q_rad.into(), s.qdot_radps.into());
            qdot = qdot.map(|v| v * setup.velocity_scale);
            if setup.swapped {
                (q, qdot) = ([q[1], q[0]], [qdot[1], qdot[0]]);
            }
            Some(ex.step(k as f64 * SIGMA, q, qdot))
        };
        if matches!(ex.phase(), Phase::Done | Phase::Aborted) {
            break;
        }
        let command = step.and_then(|s| s.command_v);
        silent = if command.is_some() { 0 } else { silent + 1 };
        let sign = if setup.reversed_from.is_some_and(|r| k >= r) {
            -1.0
        } else {
            1.0
        };
        let mut now = command.map_or(before, |v| Vector2::from(v) * sign);
        if setup.nan_holds {
            now = now.zip_map(&before, |v, b| if v.is_nan() { b } else { v });
        }
        let offset = step.map_or(0.0, |s| s.offset_s);
        let mut d = acts_after_s(setup.driver, latency_s(k) + offset, k);
        if setup.watchdog.is_some_and(|w| silent >= w) {
            (now, d) = (Vector2::zeros(), 0.0);
        }
        let n = ((d / SIGMA) * f64::from(SUBSTEPS)).round() as u32;
        let r = plant.advance_substeps(|j| if j < n { before } else { now });
        assert!(r.is_ok(), "{r:?}");
        before = now;
    }
    ex
}

fn check(driver: Driver, want: Mode, want_delay_s: f64) -> Exciter {
    check_setup(&Setup::of(driver), want, want_delay_s)
}

fn check_setup(setup: &Setup, want: Mode, want_delay_s: f64) -> Exciter {
    let ex = run_full(setup, |_| {});
    assert_eq!(ex.phase(), Phase::Done, "{:?}", ex.abort_reason());
    for joint in 0..2 {
        let r = joint_response(&ex, joint);
        let Some(r) = r else {
            panic!("joint {joint}: no fit")
        };
        eprintln!("joint {joint}: {r:?}");
        assert_eq!(r.mode, want, "joint {joint}: {r:?}");
        let p50 = r.delays.map_or(f64::NAN, |s| s.p50);
        assert!(
            (p50 - want_delay_s).abs() <= 0.00015,
            "joint {joint}: delay p50 {p50} vs {want_delay_s}: {r:?}"
        );
    }
    ex
}

/// The paper's nominal model (0.95 × the plant's motors), per joint.
fn paper_nominal(scale_inertia: f64) -> [NominalJoint; 2] {
    let m = arm_plant_sim::dc_motor::MotorParams::default();
    [0, 1].map(|j| NominalJoint {
        resistance_ohm: 0.95 * m.resistance_ohm[j],
        torque_constant: 0.95 * m.torque_constant[j],
        back_emf: 0.95 * m.back_emf[j],
        rotor_inertia: 0.95 * scale_inertia * m.rotor_inertia[j],
        rotor_damping: 0.95 * m.rotor_damping[j],
        gear_ratio: 0.95 * m.gear_ratio[j],
    })
}

fn verdict_of(e: &Excited, check: &str) -> Vec<Verdict> {
    e.findings
        .iter()
        .filter(|f| f.check == check)
        .map(|f| f.verdict)
        .collect()
}

#[test]
fn a_fixed_delay_driver_is_named_with_its_delay_its_motors_and_watchdog_pass() {
    let ex = check(Driver::Fixed(0.0006), Mode::FixedDelay, 0.0006);
    let e = analyse(&ex, &paper_nominal(1.0));
    eprintln!("{:#?}", e.findings);
    assert!(
        e.findings
            .iter()
            .all(|f| f.verdict == Verdict::Pass || f.check == "rest"),
        "{:#?}",
        e.findings
    );
    let w = e.watchdog_s.unwrap_or(f64::NAN);
    assert!((w - 0.1).abs() <= 0.002, "watchdog {w}");
    for f in &e.findings {
        eprintln!("{:<5} {:<14} {}", f.verdict.name(), f.check, f.detail);
    }
    // A nominal rotor inertia 2× too large is named; 3.16× fails.
    let twice = analyse(&ex, &paper_nominal(2.0));
    assert!(
        verdict_of(&twice, "motor_inertia").contains(&Verdict::Warn),
        "{:#?}",
        twice.findings
    );
    let far = analyse(&ex, &paper_nominal(3.16));
    assert!(
        verdict_of(&far, "motor_inertia").contains(&Verdict::Fail),
        "{:#?}",
        far.findings
    );
}

#[test]
fn samples_the_check_did_not_answer_leave_the_delay_and_contract_as_they_are() {
    // One sample in 23 and runs of three in 101 superseded before the check read them (a
    // loaded host): the fit works from the stamps, so the gaps shift nothing.
    let setup = Setup {
        skipped: |k| k % 23 == 5 || k % 101 < 3,
        ..Setup::of(Driver::Fixed(0.0004))
    };
    let ex = check_setup(&setup, Mode::FixedDelay, 0.0004);
    let e = analyse(&ex, &paper_nominal(1.0));
    // About 7 % skipped (1 in 23 and 3 in 101): counted, and a warning above 1 %.
    let skipped: Vec<_> = e.findings.iter().filter(|f| f.check == "samples").collect();
    assert!(
        skipped.len() == 1
            && skipped[0].verdict == Verdict::Warn
            && !skipped[0].detail.contains("skipped 0 "),
        "{:#?}",
        e.findings
    );
}

#[test]
fn a_driver_with_its_joint_names_swapped_fails_the_wiring_check() {
    let setup = Setup {
        swapped: true,
        ..Setup::of(Driver::Fixed(0.0006))
    };
    let ex = run_full(&setup, |_| {});
    let e = analyse(&ex, &paper_nominal(1.0));
    for f in &e.findings {
        eprintln!("{:<5} {:<14} {}", f.verdict.name(), f.check, f.detail);
    }
    let wiring: Vec<_> = e.findings.iter().filter(|f| f.check == "wiring").collect();
    assert!(
        wiring
            .iter()
            .any(|f| f.verdict == Verdict::Fail && f.detail.contains("swapped")),
        "{:#?}",
        e.findings
    );
    // Stopped by the probes: the hold never ran.
    assert_eq!(ex.phase(), Phase::Aborted);
    assert!(!ex.log().iter().any(|r| r.phase == Phase::Hold));
    assert_eq!(driver_check::exit_status(&e.findings), 2);
}

#[test]
fn a_next_tick_driver_is_named() {
    check(Driver::NextTick, Mode::NextTick, SIGMA);
}

#[test]
fn an_on_arrival_driver_is_named_with_its_latency() {
    check(Driver::OnArrival, Mode::OnArrival, 0.00018);
}

#[test]
fn a_slow_armature_fails_resolved_from_a_short_one() {
    // L/R = 1.5σ (the plant's 0.625σ × 2.4).
    let ex = run_full(&Setup::of(Driver::Fixed(0.0003)), |p| {
        p.motor.inductance_h = p.motor.inductance_h.map(|l| 2.4 * l);
    });
    assert_eq!(ex.phase(), Phase::Done, "{:?}", ex.abort_reason());
    let e = analyse(&ex, &paper_nominal(1.0));
    for (j, m) in e.motors.iter().enumerate() {
        let Some(m) = m else {
            panic!("joint {j}: no motor check")
        };
        eprintln!("joint {j}: {m:?}");
        assert!((m.tau_e_s - 0.0015).abs() <= 0.0003, "joint {j}: {m:?}");
        assert_eq!(m.lag_doubt, None, "joint {j}: {m:?}");
        let r = e.joints[j]
            .as_ref()
            .and_then(|r| Some(r.rss() / r.rss_short_tau_e?));
        assert!(r.is_some_and(|r| r < 0.8), "joint {j}: {r:?}");
    }
    assert_eq!(
        verdict_of(&e, "armature"),
        [Verdict::Fail, Verdict::Fail],
        "{:?}",
        e.findings
    );
}

#[test]
fn a_wandering_delay_never_fails_the_plants_armature() {
    // The plant's L/R is 0.625σ; a delay that wanders over most of σ blurs the two lags.
    let ex = run_full(&Setup::of(Driver::Wandering), |_| {});
    assert_eq!(ex.phase(), Phase::Done, "{:?}", ex.abort_reason());
    let e = analyse(&ex, &paper_nominal(1.0));
    for (j, m) in e.motors.iter().enumerate() {
        eprintln!("joint {j}: {m:?}\n  {:?}", e.joints[j]);
    }
    let armature: Vec<_> = e
        .findings
        .iter()
        .filter(|f| f.check == "armature")
        .collect();
    assert_eq!(armature.len(), 2, "{:?}", e.findings);
    assert!(
        armature
            .iter()
            .all(|f| f.verdict != Verdict::Fail && f.detail.contains("unclear")),
        "{armature:?}"
    );
}

#[test]
fn a_driver_without_a_watchdog_fails() {
    let setup = Setup {
        watchdog: None,
        ..Setup::of(Driver::Fixed(0.0006))
    };
    let ex = run_full(&setup, |_| {});
    let e = analyse(&ex, &paper_nominal(1.0));
    assert_eq!(e.watchdog_s, None);
    assert_eq!(
        verdict_of(&e, "watchdog"),
        [Verdict::Fail],
        "{:#?}",
        e.findings
    );
}

#[test]
fn a_driver_that_runs_away_is_stopped_at_0_v_on_the_sample_that_crosses_the_limit() {
    // The driver starts applying the voltages reversed during the hold (after the probes
    // passed): the hold pushes the arm away.
    let setup = Setup {
        reversed_from: Some(2500),
        ..Setup::of(Driver::Fixed(0.0006))
    };
    let ex = run_full(&setup, |_| {});
    assert_eq!(ex.phase(), Phase::Aborted);
    let why = ex.abort_reason().unwrap_or_default();
    assert!(why.contains("limit"), "{why}");
    let log = ex.log();
    let first = log
        .iter()
        .position(|r| r.phase == Phase::Aborted)
        .unwrap_or(log.len());
    let s = ex.settings();
    let crossed = |r: &driver_check::exciter::Row| {
        (0..2).any(|j| {
            (r.q_rad[j] - ex.posture().0[j]).abs() > s.max_travel_rad
                || r.qdot_radps[j].abs() > s.max_velocity_radps
        })
    };
    // The first sample over a limit is the first answered with 0 V, and the arm is not
    // commanded again.
    assert!(
        first < log.len() && crossed(&log[first]),
        "aborted at {first}"
    );
    assert!(!log[..first]
        .iter()
        .any(|r| r.phase != Phase::Settle && crossed(r)));
    assert!(log[first..]
        .iter()
        .all(|r| r.step.command_v == Some([0.0, 0.0])));
    let e = analyse(&ex, &paper_nominal(1.0));
    assert_eq!(driver_check::exit_status(&e.findings), 2);
}

#[test]
fn a_driver_wired_reversed_is_stopped_by_the_probes_before_any_feedback() {
    let setup = Setup {
        reversed_from: Some(0),
        ..Setup::of(Driver::Fixed(0.0006))
    };
    let ex = run_full(&setup, |_| {});
    assert_eq!(ex.phase(), Phase::Aborted);
    let why = ex.abort_reason().unwrap_or_default();
    assert!(
        why.starts_with("wiring") && why.contains("reversed"),
        "{why}"
    );
    // Nothing but the probes' open-loop ±V and 0 V was sent: no hold.
    let v = ex.settings().excite_v;
    assert!(ex.log().iter().all(|r| {
        r.step
            .command_v
            .is_some_and(|c| c.iter().all(|x| *x == 0.0 || x.abs() == v))
    }));
    assert!(!ex.log().iter().any(|r| r.phase == Phase::Hold));
    let e = analyse(&ex, &paper_nominal(1.0));
    assert_eq!(driver_check::exit_status(&e.findings), 2);
}

#[test]
fn a_velocity_in_deg_per_s_or_with_its_sign_flipped_is_stopped_by_the_probes() {
    // Without gravity the arm rests at 0 V (with it the listening checks see the fall: a joint
    // that moves is checked there, and 57 × its speed would cross the velocity limit at once).
    for (scale, naming) in [(180.0 / std::f64::consts::PI, "deg/s"), (-1.0, "sign")] {
        let setup = Setup {
            velocity_scale: scale,
            ..Setup::of(Driver::Fixed(0.0006))
        };
        let ex = run_full(&setup, |p| p.gravity_mps2 = 0.0);
        assert_eq!(ex.phase(), Phase::Aborted);
        let why = ex.abort_reason().unwrap_or_default();
        assert!(why.contains("velocity: ") && why.contains(naming), "{why}");
        assert!(!ex.log().iter().any(|r| r.phase == Phase::Hold));
        let e = analyse(&ex, &paper_nominal(1.0));
        assert_eq!(driver_check::exit_status(&e.findings), 2);
    }
}

/// The limits test against the emulated driver: (its findings, the limits measured).
fn limits_run(setup: Setup, change: impl Fn(&mut PlantParams)) -> Excited {
    let ex = run_full(
        &Setup {
            test_limits: true,
            ..setup
        },
        change,
    );
    let e = analyse(&ex, &paper_nominal(1.0));
    for f in &e.findings {
        eprintln!("{:<5} {:<14} {}", f.verdict.name(), f.check, f.detail);
    }
    e
}

#[test]
fn the_limits_test_reads_a_limiter_and_nan_as_0_v_and_names_a_driver_without() {
    // The plant's own limiter clips to 40 V and makes NaN 0 V: the contract.
    let e = limits_run(Setup::of(Driver::Fixed(0.0006)), |_| {});
    assert_eq!(
        verdict_of(&e, "limiter"),
        [Verdict::Pass; 2],
        "{:#?}",
        e.limits
    );
    assert_eq!(
        verdict_of(&e, "nan_handling"),
        [Verdict::Pass; 2],
        "{:#?}",
        e.limits
    );
    for m in e.limits.iter().flatten() {
        assert!((m.over_acted_v - 40.0).abs() < 4.0, "{m:?}");
        assert!(m.nan_acted_v.abs() < 0.3 * m.level_v.abs(), "{m:?}");
    }
    // The rest still passes (the limits test sits between the excitation and the watchdog).
    assert_eq!(verdict_of(&e, "watchdog"), [Verdict::Pass]);
    // No limiter at 40 V: the 60 V acted.
    let e = limits_run(Setup::of(Driver::Fixed(0.0006)), |p| {
        p.voltage_limit_v = 1000.0
    });
    assert!(
        verdict_of(&e, "limiter").contains(&Verdict::Fail),
        "{:#?}",
        e.limits
    );
    // NaN kept as the previous command: a warning naming it.
    let e = limits_run(
        Setup {
            nan_holds: true,
            ..Setup::of(Driver::Fixed(0.0006))
        },
        |_| {},
    );
    assert_eq!(
        verdict_of(&e, "nan_handling"),
        [Verdict::Warn; 2],
        "{:#?}",
        e.limits
    );
}
