//! The law's real-time additions in the closed loop with the simulated arm (no DDS): the gap
//! bridge, the driver's applied-voltage report, and the delay-augmented LQ design.

#![allow(clippy::unwrap_used)] // tests: a failed unwrap is a failed test

use arm_plant_sim::ArmPlant;
use closed_loop::offline;
use nalgebra::Vector2;
use rand::{Rng, SeedableRng};
use rodr_controller::riccati_gain::RiccatiGain;
use rodr_controller::{Command, ControllerParams, LqDesign, RodrController, Sample};

fn sample_of(plant: &ArmPlant, t_s: f64) -> Sample {
    let s = plant.state();
    Sample {
        t_s,
        q_rad: s.q_rad,
        qdot_radps: s.qdot_radps,
    }
}

/// paper-sim2 (zero initial error): the plant and a controller with `params`.
fn sim2(params: ControllerParams) -> (ArmPlant, RodrController) {
    let s = offline::scenario("paper-sim2").unwrap();
    (
        ArmPlant::new(s.plant).unwrap(),
        RodrController::new(params).unwrap(),
    )
}

/// paper-sim2 run to sample `k_gap`, then `gap` samples not delivered while the driver holds
/// the last command; the answer to the sample after the gap read as one period, and bridged.
fn across_a_gap(k_gap: u64, gap: u64) -> (Command, Command, Command) {
    let (mut plant, mut ctl) = sim2(ControllerParams::default());
    let mut last = None;
    for k in 0..k_gap {
        let c = ctl.step(&sample_of(&plant, k as f64 * 1e-3)).unwrap();
        plant.advance(&c.voltage_v).unwrap();
        last = Some(c);
    }
    let before = last.unwrap();
    for _ in 0..gap {
        plant.advance(&before.voltage_v).unwrap();
    }
    let after = sample_of(&plant, (k_gap + gap) as f64 * 1e-3);
    let spurious = ctl.clone().step(&after).unwrap();
    ctl.bridge_gap();
    (before, spurious, ctl.step(&after).unwrap())
}

#[test]
fn a_gap_in_the_samples_is_not_read_as_uncertainty() {
    // 139 ms without samples (the README's worst measured stall) while the driver holds the
    // last command, at points along the path: eq. (24) over the gap would book 139 periods of
    // motion as one.
    let mut worst = 0.0_f64;
    for k_gap in (3000..23_000).step_by(500) {
        let (before, spurious, bridged) = across_a_gap(k_gap, 139);
        assert_eq!(
            bridged.lumped_uncertainty_v, before.lumped_uncertainty_v,
            "the estimate is held over the gap"
        );
        worst = worst.max((spurious.voltage_v - bridged.voltage_v).amax());
    }
    eprintln!("largest spurious correction after a 139 ms gap: {worst:.2} V");
    assert!(
        worst > 10.0,
        "the gap read as uncertainty moves V by only {worst} V"
    );
}

/// paper-sim2 for `samples` with each command acting a random d_k ∈ [0.2σ, 0.95σ] late (the
/// driver holds V_{k-1} until then) and one in `lost_in` never arriving (the driver holds the
/// previous one). Max end-point error over the last half.
fn jittered_run(params: ControllerParams, samples: u64, lost_in: u32) -> f64 {
    let (mut plant, mut ctl) = sim2(params);
    let lengths = plant.params().link.length_m;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let mut previous_v = Vector2::zeros();
    let mut max_err = 0.0_f64;
    for k in 0..samples {
        let s = sample_of(&plant, k as f64 * 1e-3);
        let c = ctl.step(&s).unwrap();
        if k > samples / 2 {
            let p = arm_plant_sim::kinematics::forward(lengths, &s.q_rad);
            let p_d = arm_plant_sim::kinematics::forward(lengths, &c.desired.q_rad);
            max_err = max_err.max((p_d - p).norm());
        }
        let delay_substeps: u32 = rng.gen_range(2..=9);
        let v = if rng.gen_range(0..lost_in) == 0 {
            previous_v
        } else {
            c.voltage_v
        };
        plant
            .advance_delayed(&previous_v, &v, delay_substeps)
            .unwrap();
        previous_v = v;
    }
    max_err
}

#[test]
fn jittered_and_lost_commands_held_by_the_driver_are_absorbed_by_the_estimate() {
    // The driver holds the previous command when a new one is late or lost; the law needs no
    // report of it: the time-delay estimate books the missing action as uncertainty and makes
    // it up at the next sample. Known only the mean delay, it tracks; the paper's law does not.
    let n = 8000;
    let paper = jittered_run(ControllerParams::default(), n, 4);
    let mean_delay = ControllerParams {
        actuation_delay_s: 0.000575,
        lq_design: LqDesign::DelayAugmented,
        ..ControllerParams::default()
    };
    let modelled = jittered_run(mean_delay, n, 4);
    eprintln!("max error, last 4 s, 1 in 4 commands lost: paper {paper:.3e}, mean-delay model {modelled:.3e} m");
    assert!(modelled < 5e-4, "{modelled}");
    assert!(paper > 10.0 * modelled, "{paper} vs {modelled}");
}

#[test]
fn the_delay_augmented_design_is_stable_and_tracks_a_next_tick_driver() {
    let m = rodr_controller::nominal_model::NominalModel::new(&Default::default(), 1e-3).unwrap();
    let weights = rodr_controller::LqWeights::default();
    for delta in [0.0, 0.5, 1.0] {
        let g = RiccatiGain::delay_augmented(&m.a, &m.b, &weights, delta).converged(1_000_000);
        assert!(g.is_converged(), "δ = {delta}");
        let r = g
            .closed_loop_eigenvalues()
            .iter()
            .map(|z| z.norm())
            .fold(0.0, f64::max);
        assert!(r < 1.0, "δ = {delta}: spectral radius {r}");
    }
    // A command acting one whole sample late: the paper's design saturates, the augmented one
    // tracks.
    let mut s = offline::scenario("paper-sim1")
        .unwrap()
        .with_duration(20.0)
        .with_actuation_delay(1e-3);
    s.controller.actuation_delay_s = 1e-3;
    let paper = offline::run(&s, |_| {}).unwrap();
    s.controller.lq_design = LqDesign::DelayAugmented;
    let augmented = offline::run(&s, |_| {}).unwrap();
    assert!(paper.saturated_samples > 1000, "{paper:?}");
    assert_eq!(augmented.saturated_samples_after_1s, 0, "{augmented:?}");
    assert!(augmented.final_error_norm_m < 5e-4, "{augmented:?}");
}

/// docs/DESIGN.md: told a true actuation delay d, the paper's design (the estimate books it, the
/// gain does not know it) chatters from d = 0.95σ on the paper's arm; the augmented one holds.
#[test]
fn the_paper_design_breaks_between_0_9_and_0_95_of_a_period_and_the_augmented_one_holds() {
    let rms_step = |d: f64, design: LqDesign| {
        let mut s = offline::scenario("paper-sim1")
            .unwrap()
            .with_actuation_delay(d);
        // 0.95 ms is on the input grid of 20 substeps per σ (50 µs).
        s.plant.integrator.substeps = 20;
        s.controller.actuation_delay_s = d;
        s.controller.lq_design = design;
        let r = offline::run(&s, |_| {}).unwrap();
        let step = r.rms_voltage_step_v.iter().fold(0.0_f64, |a, b| a.max(*b));
        eprintln!(
            "d = {d}, {design:?}: RMS step {step:.2} V, last period {:.2e} m",
            r.max_error_norm_last_period_m
        );
        step
    };
    assert!(rms_step(0.0009, LqDesign::Paper) < 2.0);
    assert!(rms_step(0.00095, LqDesign::Paper) > 5.0);
    for d in [0.0009, 0.00095] {
        assert!(rms_step(d, LqDesign::DelayAugmented) < 1.0, "d = {d}");
    }
}

/// docs/DESIGN.md: not told of a delay d, the paper's law holds to d = 150 µs (its error within
/// 10 % of lockstep's, its voltage step within 2.5×) and chatters from 200 µs (the plant at 20
/// substeps per σ: both on its grid).
#[test]
fn the_paper_law_not_told_a_delay_holds_to_150_us_and_chatters_from_200_us() {
    let run = |d: f64| {
        let mut s = offline::scenario("paper-sim1")
            .unwrap()
            .with_actuation_delay(d);
        s.plant.integrator.substeps = 20;
        let r = offline::run(&s, |_| {}).unwrap();
        let step = r.rms_voltage_step_v.iter().fold(0.0_f64, |a, b| a.max(*b));
        eprintln!(
            "d = {d}: RMS step {step:.2} V, last period {:.3e} m",
            r.max_error_norm_last_period_m
        );
        (step, r.max_error_norm_last_period_m)
    };
    let (lockstep_step, lockstep) = run(0.0);
    let (step, held) = run(0.00015);
    assert!(held < 1.1 * lockstep, "{held} vs {lockstep}");
    assert!(step < 2.5 * lockstep_step, "{step} vs {lockstep_step}");
    let (step, _) = run(0.0002);
    assert!(step > 5.0, "{step}");
}
