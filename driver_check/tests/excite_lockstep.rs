//! The excitation and its analysis against the simulated arm stepped in lockstep by an emulated
//! driver of each contract (the plant's own integrator, 100 substeps per σ so a delay resolves
//! to 10 µs), the paper's ±4 V disturbance on.

use arm_plant_sim::{ArmPlant, PlantParams};
use driver_check::contract::{measure, Mode};
use driver_check::exciter::{ExciteSettings, Exciter, Phase};
use driver_check::fit::Trace;
use nalgebra::Vector2;

const SIGMA: f64 = 0.001;
const SUBSTEPS: u32 = 100;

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
    let mut params = PlantParams::default();
    change(&mut params);
    params.integrator.substeps = SUBSTEPS;
    let mut plant = match ArmPlant::new(params) {
        Ok(p) => p,
        Err(e) => panic!("plant: {e}"),
    };
    let mut ex = Exciter::new(ExciteSettings::new(SIGMA, 10.0));
    let mut before = Vector2::zeros();
    for k in 0..20_000 {
        let s = plant.state();
        let step = ex.step(s.q_rad.into(), s.qdot_radps.into());
        if matches!(ex.phase(), Phase::Done | Phase::Aborted) {
            break;
        }
        let now = step.command_v.map_or(before, Vector2::from);
        let d = acts_after_s(driver, latency_s(k) + step.offset_s);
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

fn check(driver: Driver, want: Mode, want_delay_s: f64) {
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
}

#[test]
fn a_fixed_delay_driver_is_named_with_its_delay() {
    check(Driver::Fixed(0.0006), Mode::FixedDelay, 0.0006);
}

#[test]
fn a_next_tick_driver_is_named() {
    check(Driver::NextTick, Mode::NextTick, SIGMA);
}

#[test]
fn an_on_arrival_driver_is_named_with_its_latency() {
    check(Driver::OnArrival, Mode::OnArrival, 0.00018);
}
