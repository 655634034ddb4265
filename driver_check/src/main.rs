//! `rodr-driver-check`: what a hardware driver's joint states say about it against the driver
//! contract (README, "Putting it on your robot"). This version reads a recording of the driver
//! (`rodr-bag record -o driver.mcap --topics /joint_states` while the driver runs, no controller
//! needed): the recorder's receive times stand for the controller's arrivals. Prints a finding
//! per check (`--json`: one JSON line); exit 0 all pass, 1 a warning, 2 a failure or bad input.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Parser;
use driver_check::{exit_status, listen_findings, overall, Received};

/// Checks a recorded driver's /joint_states against the driver contract.
#[derive(Debug, Parser)]
#[command(name = "rodr-driver-check")]
struct Args {
    /// A bag (.mcap or rosbag2 directory) holding the driver's joint states.
    #[arg(long)]
    bag: PathBuf,
    /// The joint-state topic.
    #[arg(long, default_value = "/joint_states")]
    topic: String,
    /// The controller's joint_names, comma-separated, in motor order.
    #[arg(long, default_value = "joint1,joint2")]
    joint_names: String,
    /// The controller's sampling period σ, s.
    #[arg(long, default_value_t = 0.001)]
    sigma: f64,
    /// One JSON line instead of the table.
    #[arg(long)]
    json: bool,
}

fn main() -> ExitCode {
    let args = match Args::try_parse() {
        Ok(a) => a,
        Err(e) => {
            let _ = e.print();
            return ExitCode::from(if e.use_stderr() { 2 } else { 0 });
        }
    };
    match run(&args) {
        Ok(code) => code,
        Err(msg) => {
            eprintln!("rodr-driver-check: {msg}");
            ExitCode::from(2)
        }
    }
}

fn run(args: &Args) -> Result<ExitCode, String> {
    if !(args.sigma.is_finite() && args.sigma > 0.0 && args.sigma <= 1.0) {
        return Err(format!("--sigma {}: must lie in (0, 1] s", args.sigma));
    }
    let names: Vec<String> = args
        .joint_names
        .split(',')
        .map(|s| s.trim().to_owned())
        .collect();
    if names.len() != 2 || names.iter().any(String::is_empty) {
        return Err(format!(
            "--joint-names {}: two names, comma-separated",
            args.joint_names
        ));
    }
    let samples = read(args)?;
    let findings = listen_findings(&samples, &names, args.sigma);
    if args.json {
        let line = serde_json::json!({
            "verdict": overall(&findings),
            "samples": samples.len(),
            "findings": findings,
        });
        println!("{line}");
    } else {
        println!(
            "{} joint states on {} in {}",
            samples.len(),
            args.topic,
            args.bag.display()
        );
        for f in &findings {
            println!("{:<5} {:<17} {}", f.verdict.name(), f.check, f.detail);
        }
    }
    let code = exit_status(&findings);
    Ok(ExitCode::from(u8::try_from(code).unwrap_or(2)))
}

/// The recorded joint states, each with its receive time.
fn read(args: &Args) -> Result<Vec<Received>, String> {
    let bag = bags::Bag::open(&args.bag).map_err(|e| e.to_string())?;
    if bag.channel(&args.topic).is_none() {
        return Err(format!("{}: no topic {}", args.bag.display(), args.topic));
    }
    let mut out = Vec::new();
    for m in bag
        .messages_on(&[args.topic.as_str()])
        .map_err(|e| e.to_string())?
    {
        let m = m.map_err(|e| e.to_string())?;
        let js: msgs::JointState = m.decode().map_err(|e| e.to_string())?;
        out.push(Received {
            stamp_ns: js.header.stamp.as_nanos(),
            arrival_ns: i64::try_from(m.log_time_ns).unwrap_or(i64::MAX),
            name: js.name,
            position: js.position,
            velocity: js.velocity,
        });
    }
    Ok(out)
}
