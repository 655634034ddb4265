//! The offline closed loop: a control law ([`rodr_controller::law`]) and the simulated arm in one process,
//! no DDS.
//! Sample k: the plant's state at t_k = k·σ goes to the controller, whose V_k the plant holds over
//! [t_k, t_k + σ). The lockstep node pair does exactly this over DDS and must give the same bits.

use crate::error::{invalid, ClosedLoopError};
use crate::run_summary::{RunInfo, RunSummary, SummaryBuilder};
use arm_plant_sim::kinematics;
use arm_plant_sim::{ArmPlant, PlantParams};
use nalgebra::Vector2;
use rodr_controller::trajectory::DesiredState;
use rodr_controller::{ControllerKind, ControllerParams, Sample};
use std::time::Instant;

/// Largest number of samples of one offline run (the summary keeps a row per sample).
pub const MAX_SAMPLES: u64 = 100_000_000;

/// Names of the scenarios of DESIGN.md.
pub const SCENARIOS: &[&str] = &["paper-sim1", "paper-sim2", "paper-sim3"];

/// A closed-loop run: the real system, the controller and the duration.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    pub name: String,
    pub plant: PlantParams,
    pub controller: ControllerParams,
    pub duration_s: f64,
    /// Delay d from sample k to the moment V_k acts on the plant, s (0 = the lockstep ideal):
    /// the plant holds V_{k-1} over [t_k, t_k + d), as a real-time loop does.
    pub actuation_delay_s: f64,
}

/// DESIGN.md's scenarios: `paper-sim1` (P(0) = [1, 1] m at rest) and `paper-sim2` (zero initial
/// error), both with the disturbance on (seed 0), 40 s, σ = 1 ms; `paper-sim3` is Simulation 1's
/// conditions with the RTOMNDR law (section 6: "all conditions including the initial errors are
/// given the same as simulation 1").
pub fn scenario(name: &str) -> Result<Scenario, ClosedLoopError> {
    let mut controller = ControllerParams::default();
    let mut plant = PlantParams::default();
    match name {
        "paper-sim1" => {}
        "paper-sim3" => controller.controller = ControllerKind::Rtomndr,
        "paper-sim2" => {
            let d = rodr_controller::trajectory::ReferenceGenerator::new(
                controller.trajectory.clone(),
            )?
            .sample(0.0);
            plant.initial.positions_rad = Some([d.q_rad[0], d.q_rad[1]]);
            plant.initial.end_point_m = None;
            plant.initial.velocities_radps = [d.qdot_radps[0], d.qdot_radps[1]];
        }
        other => return Err(ClosedLoopError::UnknownScenario(other.to_string())),
    }
    Ok(Scenario {
        name: name.to_string(),
        plant,
        controller,
        duration_s: 40.0,
        actuation_delay_s: 0.0,
    })
}

impl Scenario {
    /// Sets σ for both the controller and the plant's zero-order hold.
    pub fn with_sigma(mut self, sigma_s: f64) -> Self {
        self.controller.sigma_s = sigma_s;
        self.plant.sigma_s = sigma_s;
        self
    }

    /// Sets the disturbance seed.
    pub fn with_seed(mut self, seed: u64) -> Self {
        self.plant.disturbance.seed = seed;
        self
    }

    /// Turns the disturbance off.
    pub fn without_disturbance(mut self) -> Self {
        self.plant.disturbance.amplitude_v = 0.0;
        self
    }

    /// Sets the duration, s.
    pub fn with_duration(mut self, duration_s: f64) -> Self {
        self.duration_s = duration_s;
        self
    }

    /// Sets the plant-side actuation delay, s (a multiple of σ/substeps, the plant's input grid;
    /// [`run`] refuses another).
    pub fn with_actuation_delay(mut self, delay_s: f64) -> Self {
        self.actuation_delay_s = delay_s;
        self
    }

    /// Number of control samples N = round(duration / σ).
    pub fn samples(&self) -> u64 {
        let n = (self.duration_s / self.controller.sigma_s).round();
        if n.is_finite() && n > 0.0 {
            n as u64
        } else {
            0
        }
    }

    /// The fixed fields of the summary.
    pub fn run_info(&self) -> RunInfo {
        RunInfo {
            scenario: self.name.clone(),
            controller: self.controller.controller.name().into(),
            sigma_s: self.controller.sigma_s,
            seed: self.plant.disturbance.seed,
            disturbance: self.plant.disturbance.amplitude_v > 0.0,
            link_length_m: self.plant.link.length_m,
            voltage_limit_v: self.controller.voltage_limit_v,
            period_s: self.controller.trajectory.period_s().min(self.duration_s),
        }
    }
}

/// One control sample of a run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SampleRecord {
    pub k: u64,
    pub t_s: f64,
    pub q_rad: Vector2<f64>,
    pub qdot_radps: Vector2<f64>,
    pub desired: DesiredState,
    /// V_k as commanded (after the controller's clip), V.
    pub voltage_v: Vector2<f64>,
    /// P_d − P, m.
    pub error_m: Vector2<f64>,
}

/// Runs the scenario; `on_sample` sees every sample in order. Returns the run summary.
pub fn run(
    scenario: &Scenario,
    mut on_sample: impl FnMut(&SampleRecord),
) -> Result<RunSummary, ClosedLoopError> {
    if !(scenario.duration_s.is_finite() && scenario.duration_s > 0.0) {
        return Err(invalid(
            "duration_s",
            format!("{} must be finite and > 0", scenario.duration_s),
        ));
    }
    if scenario.plant.sigma_s != scenario.controller.sigma_s {
        return Err(invalid(
            "sigma_s",
            "the plant's hold period and the controller's σ differ",
        ));
    }
    let started = Instant::now();
    let mut plant =
        ArmPlant::new(scenario.plant).map_err(|e| ClosedLoopError::Plant(e.to_string()))?;
    let mut controller = rodr_controller::build(scenario.controller.clone())?;
    let n = scenario.samples();
    if n > MAX_SAMPLES {
        return Err(invalid(
            "duration_s",
            format!(
                "{n} samples (duration / σ) is more than the {MAX_SAMPLES} an offline run takes"
            ),
        ));
    }
    let sigma = scenario.controller.sigma_s;
    let lengths = scenario.plant.link.length_m;
    let mut summary = SummaryBuilder::with_capacity(scenario.run_info(), n as usize);
    let substeps = scenario.plant.integrator.substeps;
    let delay = scenario.actuation_delay_s;
    if !(delay.is_finite() && (0.0..=sigma).contains(&delay)) {
        return Err(invalid(
            "actuation_delay_s",
            format!("{delay} must lie in [0, σ]"),
        ));
    }
    let delay_substeps = arm_plant_sim::actuation::delay_substeps(delay, sigma, substeps)
        .map_err(|e| ClosedLoopError::Plant(e.to_string()))?;
    let mut previous_v = nalgebra::Vector2::zeros();
    for k in 0..n {
        let t_s = rodr_controller::sampling::sample_time_s(k as i64, sigma);
        let state = plant.state();
        let command = controller.step(&Sample {
            t_s,
            q_rad: state.q_rad,
            qdot_radps: state.qdot_radps,
        })?;
        // P_d − P once (eq. 58), for the summary and the caller.
        let error_m = kinematics::forward(lengths, &command.desired.q_rad)
            - kinematics::forward(lengths, &state.q_rad);
        summary.push_error(t_s, &error_m, &command.voltage_v);
        on_sample(&SampleRecord {
            k,
            t_s,
            q_rad: state.q_rad,
            qdot_radps: state.qdot_radps,
            desired: command.desired,
            voltage_v: command.voltage_v,
            error_m,
        });
        plant
            .advance_delayed(&previous_v, &command.voltage_v, delay_substeps)
            .map_err(|e| ClosedLoopError::Plant(e.to_string()))?;
        previous_v = command.voltage_v;
    }
    Ok(summary.finish(started.elapsed().as_secs_f64()))
}
