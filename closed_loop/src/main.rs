//! `rodr-offline`: one process, the controller and the simulated arm, no DDS.

use clap::Parser;
use closed_loop::offline::{self, SampleRecord};
use std::io::Write;
use std::path::PathBuf;

/// Runs a paper scenario in closed loop with the simulated arm, in one process (no DDS).
#[derive(Debug, Parser)]
#[command(name = "rodr-offline")]
struct Args {
    /// Scenario: paper-sim1 (P(0) = [1, 1] m), paper-sim2 (zero initial error) or paper-sim3
    /// (Simulation 1's conditions with the RTOMNDR law).
    #[arg(long, default_value = "paper-sim1")]
    scenario: String,
    /// Sampling period σ, s.
    #[arg(long)]
    sigma: Option<f64>,
    /// Disturbance seed.
    #[arg(long)]
    seed: Option<u64>,
    /// Duration, s.
    #[arg(long)]
    duration: Option<f64>,
    /// Delay from each sample to the moment its command acts on the plant, s (0 ≤ d ≤ σ).
    #[arg(long, default_value_t = 0.0)]
    actuation_delay: f64,
    /// Tell the controller about the delay (its time-delay estimate then books the last period's
    /// input as the two commands that acted in it).
    #[arg(long)]
    compensate_delay: bool,
    /// The model the LQ gain is designed on: paper, or delay_augmented (knows the delay; use
    /// with --compensate-delay).
    #[arg(long, default_value = "paper")]
    lq_design: String,
    /// The control law: rodr, rtomndr or pd (default: the scenario's).
    #[arg(long)]
    controller: Option<String>,
    /// The lag every law is told, the same for each: none (a compensated delay only) or
    /// armature (also the armature's L/R, by the rule of `rodr_controller::armature_lag`; RODR
    /// then designs on the delay-augmented model, RTOMNDR's deadbeat knows it).
    #[arg(long, value_name = "MODEL", conflicts_with = "lq_design")]
    lag_model: Option<String>,
    /// Tell every law this lag λ, s (0 ≤ λ ≤ σ), instead of a lag model's: for sweeping it.
    #[arg(long, value_name = "S", conflicts_with_all = ["lq_design", "lag_model"])]
    known_lag: Option<f64>,
    /// Multiply the position entries of RODR's LQ weight Q (eq. 30) by K: the position error's
    /// time constant becomes 1/√K s (the paper's Q = 1e8·I, R = I: 1 s).
    #[arg(long, value_name = "K")]
    lq_q_position_scale: Option<f64>,
    /// The plant's armature inductance L of both motors, H (Table 2's 1 mH by default).
    #[arg(long, value_name = "H")]
    inductance: Option<f64>,
    /// Turn the disturbance off.
    #[arg(long)]
    no_disturbance: bool,
    /// Write a row per sample: t, q, q̇, q_d, V, e_x, e_y.
    #[arg(long, value_name = "FILE")]
    csv: Option<PathBuf>,
    /// Print the run summary as one JSON line.
    #[arg(long)]
    json: bool,
}

fn main() {
    let argv: Vec<String> = std::env::args().collect();
    std::process::exit(cli(&argv));
}

/// Runs the command line `argv` (the program name first); returns the exit status.
fn cli(argv: &[String]) -> i32 {
    let args = match Args::try_parse_from(argv) {
        Ok(a) => a,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return code;
        }
    };
    match run(&args) {
        Ok(()) => 0,
        Err(msg) => {
            eprintln!("rodr-offline: {msg}");
            1
        }
    }
}

fn run(args: &Args) -> Result<(), String> {
    let mut scenario = offline::scenario(&args.scenario).map_err(|e| e.to_string())?;
    if let Some(s) = args.sigma {
        scenario = scenario.with_sigma(s);
    }
    if let Some(s) = args.seed {
        scenario = scenario.with_seed(s);
    }
    if let Some(d) = args.duration {
        scenario = scenario.with_duration(d);
    }
    if let Some(l) = args.inductance {
        scenario.plant.motor.inductance_h = [l, l];
    }
    scenario = scenario.with_actuation_delay(args.actuation_delay);
    if args.compensate_delay {
        scenario.controller.actuation_delay_s = args.actuation_delay;
    }
    scenario.controller.lq_design = match args.lq_design.as_str() {
        "paper" => rodr_controller::LqDesign::Paper,
        "delay_augmented" => rodr_controller::LqDesign::DelayAugmented,
        other => return Err(format!("--lq-design {other}: use paper or delay_augmented")),
    };
    if let Some(name) = &args.controller {
        scenario.controller.controller = rodr_controller::ControllerKind::parse(name)
            .map_err(|e| format!("--controller: {e}"))?;
    }
    if let Some(model) = &args.lag_model {
        let model =
            closed_loop::LagModel::parse("--lag-model", model).map_err(|e| e.to_string())?;
        let known = if args.compensate_delay {
            args.actuation_delay
        } else {
            0.0
        };
        scenario = scenario.with_lag_model(model, known);
    }
    if let Some(lag) = args.known_lag {
        if !(lag.is_finite() && (0.0..=scenario.controller.sigma_s).contains(&lag)) {
            return Err(format!("--known-lag {lag}: must lie in [0, σ]"));
        }
        scenario.controller.know_lag(lag);
    }
    if let Some(k) = args.lq_q_position_scale {
        if !(k.is_finite() && k > 0.0) {
            return Err(format!("--lq-q-position-scale {k}: must be finite and > 0"));
        }
        scenario = scenario.with_q_position_scale(k);
    }
    if args.no_disturbance {
        scenario = scenario.without_disturbance();
    }
    let mut csv = match &args.csv {
        Some(path) => {
            let f = std::fs::File::create(path)
                .map_err(|e| format!("cannot create {}: {e}", path.display()))?;
            let mut w = std::io::BufWriter::new(f);
            writeln!(
                w,
                "t_s,q1_rad,q2_rad,qdot1_radps,qdot2_radps,qd1_rad,qd2_rad,v1_v,v2_v,e_x_m,e_y_m"
            )
            .map_err(|e| e.to_string())?;
            Some(w)
        }
        None => None,
    };
    let mut write_error: Option<std::io::Error> = None;
    let summary = offline::run(&scenario, |r: &SampleRecord| {
        if let (Some(w), None) = (csv.as_mut(), write_error.as_ref()) {
            if let Err(e) = writeln!(
                w,
                "{},{},{},{},{},{},{},{},{},{},{}",
                r.t_s,
                r.q_rad[0],
                r.q_rad[1],
                r.qdot_radps[0],
                r.qdot_radps[1],
                r.desired.q_rad[0],
                r.desired.q_rad[1],
                r.voltage_v[0],
                r.voltage_v[1],
                r.error_m[0],
                r.error_m[1]
            ) {
                write_error = Some(e);
            }
        }
    })
    .map_err(|e| e.to_string())?;
    if let Some(e) = write_error {
        return Err(format!("writing the CSV failed: {e}"));
    }
    if let Some(mut w) = csv {
        w.flush()
            .map_err(|e| format!("writing the CSV failed: {e}"))?;
    }
    if args.json {
        println!(
            "{}",
            serde_json::to_string(&summary).map_err(|e| e.to_string())?
        );
    } else {
        println!("{summary}");
    }
    Ok(())
}
