//! The excitation and its analysis against the simulated arm stepped in lockstep by an emulated
//! driver of each contract (the plant's own integrator, 100 substeps per σ so a delay resolves
//! to 10 µs), the paper's ±4 V disturbance on.

use arm_plant_sim::{ArmPlant, PlantParams};
use driver_check::contract::{measure, Mode};
use driver_check::excited::{analyse, Excited, NominalJoint};
use driver_check::exciter::{ExciteSettings, Exciter, Phase};
use driver_check::fit::Trace;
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
}

/// The check's command reaches the driver this long after the sample (plus its wait), s.
fn latency_s(k: usize) -> f64 {
    0.00012 + 0.00003 * ((k * 7919) % 5) as f64
}

fn acts_after_s(driver: Driver, arrival_s: f64) -> f64 {
    match driver {
        Driver::Fixed(d) => d.max(arrival_s),
        Driver::NextTick => SIGMA,
        Driver::OnArrival => arrival_s,
    }
}

fn run(driver: Driver) -> Exciter {
    run_with(driver, |_| {})
}

fn run_with(driver: Driver, change: impl Fn(&mut PlantParams)) -> Exciter {
    run_full(driver, Some(WATCHDOG_SAMPLES), 1.0, change)
}

fn run_full(
    driver: Driver,
    watchdog: Option<usize>,
    sign: f64,
    change: impl Fn(&mut PlantParams),
) -> Exciter {
    let mut params = PlantParams::default();
    change(&mut params);
    params.integrator.substeps = SUBSTEPS;
    let mut plant = match ArmPlant::new(params) {
        Ok(p) => p,
        Err(e) => panic!("plant: {e}"),
    };
    let mut ex = Exciter::new(ExciteSettings::new(SIGMA, 10.0));
    let mut before = Vector2::zeros();
    let mut silent = 0;
    for k in 0..20_000 {
        let s = plant.state();
        let step = ex.step(s.q_rad.into(), s.qdot_radps.into());
        if matches!(ex.phase(), Phase::Done | Phase::Aborted) {
            break;
        }
        silent = if step.command_v.is_some() {
            0
        } else {
            silent + 1
        };
        let mut now = step.command_v.map_or(before, |v| Vector2::from(v) * sign);
        let mut d = acts_after_s(driver, latency_s(k) + step.offset_s);
        if watchdog.is_some_and(|w| silent >= w) {
            (now, d) = (Vector2::zeros(), 0.0);
        }
        let n = ((d / SIGMA) * f64::from(SUBSTEPS)).round() as u32;
        let r = plant.advance_substeps(|j| if j < n { before } else { now });
        assert!(r.is_ok(), "{r:?}");
        before = now;
    }
    ex
}

fn trace_of(ex: &Exciter, joint: usize) -> (Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>) {
    let rows = ex.log().iter().filter(|r| r.phase == Phase::Excite(joint));
    let mut out = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for r in rows {
        out.0.push(r.qdot_radps[joint]);
        out.3.push(r.qdot_radps[1 - joint]);
        out.1.push(r.step.command_v.map_or(0.0, |v| v[joint]));
        out.2.push(r.step.offset_s);
    }
    out
}

fn check(driver: Driver, want: Mode, want_delay_s: f64) -> Exciter {
    let ex = run(driver);
    assert_eq!(ex.phase(), Phase::Done, "{:?}", ex.abort_reason());
    for joint in 0..2 {
        let (w, u, o, other) = trace_of(&ex, joint);
        let t = Trace {
            sigma_s: SIGMA,
            omega: &w,
            other_omega: &other,
            u: &u,
            offset_s: &o,
        };
        let r = measure(&t, ex.settings().excite_v);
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
fn a_next_tick_driver_is_named() {
    check(Driver::NextTick, Mode::NextTick, SIGMA);
}

#[test]
fn an_on_arrival_driver_is_named_with_its_latency() {
    check(Driver::OnArrival, Mode::OnArrival, 0.00018);
}

#[test]
fn a_driver_without_a_watchdog_fails() {
    let ex = run_full(Driver::Fixed(0.0006), None, 1.0, |_| {});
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
    // The driver applies the voltage reversed: the hold pushes the arm away.
    let ex = run_full(Driver::Fixed(0.0006), Some(WATCHDOG_SAMPLES), -1.0, |_| {});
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
