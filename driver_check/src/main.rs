//! `rodr-driver-check`: a hardware driver measured against the driver contract (README,
//! "Putting it on your robot"), and the controller parameters that fit it.
//!
//! - Live (default): joins the domain (ROS_DOMAIN_ID) as the controller would, finds the
//!   `/joint_states` publishers and their QoS, listens `--listen-s` seconds and checks the
//!   samples; sends nothing.
//! - `--excite`: then small bounded commands on `/motor_voltages`, one joint at a time, for the
//!   actuation contract and delay, the motor model and the watchdog (0 V on every exit).
//! - `--bag FILE`: the listening checks on a recording instead (no DDS).
//!
//! Exit 0 all pass, 1 a warning, 2 a failure or bad input (nothing sent), 130/143 on a signal.

mod shell;

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use clap::Parser;
use driver_check::excited::{analyse, Excited};
use driver_check::exciter::{ExciteSettings, Exciter};
use driver_check::params_file::{
    contract_choices, nominal_notes, qos_choice, render, timeout_choice,
};
use driver_check::{exit_status, listen_findings, overall, Finding, Received, Verdict};
use rodr_controller::lockstep_rules::JointMap;
use shell::live::{publishers_finding, Ended, Live};
use shell::Controller;

/// Measures a driver against the driver contract; writes the controller parameters that fit.
#[derive(Debug, Parser)]
#[command(name = "rodr-driver-check")]
struct Args {
    /// The controller's params file (joint_names, sigma_s, voltage_limit_v, nominal.*, qos.*);
    /// without it the controller's defaults.
    #[arg(long)]
    params_file: Option<PathBuf>,
    /// Seconds to listen to /joint_states.
    #[arg(long, default_value_t = 3.0)]
    listen_s: f64,
    /// Seconds to wait for a driver on the domain.
    #[arg(long, default_value_t = 10.0)]
    discovery_timeout_s: f64,
    /// Excite the driver (sends commands: the arm moves).
    #[arg(long)]
    excite: bool,
    /// No command exceeds this, V (default min(10, voltage_limit_v); never above it).
    #[arg(long)]
    max_voltage: Option<f64>,
    /// Abort (0 V, exit 2) when a joint moves farther than this from its posture, rad.
    #[arg(long, default_value_t = 0.2)]
    max_travel_rad: f64,
    /// Abort (0 V, exit 2) when a joint is faster than this, rad/s.
    #[arg(long, default_value_t = 1.0)]
    max_velocity_radps: f64,
    /// With --excite, also test the driver's limiter and NaN handling: per joint 3 ms of 1.5 ×
    /// voltage_limit_v and 5 ms of NaN (a driver without them drives the motor past its rating).
    #[arg(long, requires = "excite")]
    test_limits: bool,
    /// Seconds of excitation per joint.
    #[arg(long, default_value_t = 3.0)]
    excite_s: f64,
    /// Write the controller parameters that fit the driver to this params file.
    #[arg(long)]
    write_params: Option<PathBuf>,
    /// A recording of the driver's /joint_states instead of the live domain (no DDS).
    #[arg(long, conflicts_with_all = ["excite", "write_params"])]
    bag: Option<PathBuf>,
    /// The joint-state topic in the bag.
    #[arg(long, default_value = "/joint_states")]
    topic: String,
    /// Write the excitation's samples and commands to this CSV (phase, stamp, q, q̇, command,
    /// wait).
    #[arg(long)]
    excitation_csv: Option<PathBuf>,
    /// No progress on stderr.
    #[arg(long)]
    quiet: bool,
    /// One JSON line instead of the table.
    #[arg(long)]
    json: bool,
    /// SCHED_FIFO priority 1-99 for every thread of the check (0 = the normal scheduler), set
    /// before DDS starts: the check times each command to tens of µs, and on a busy machine a
    /// check on the normal scheduler answers late and blurs the contract (run it at the
    /// driver's priority or above).
    #[arg(long, default_value_t = 0, value_parser = clap::value_parser!(u8).range(0..=99))]
    realtime_priority: u8,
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
        Ok(code) => ExitCode::from(code),
        Err(msg) => {
            eprintln!("rodr-driver-check: {msg}");
            ExitCode::from(2)
        }
    }
}

fn seconds(name: &str, v: f64, max: f64) -> Result<Duration, String> {
    if v.is_finite() && v > 0.0 && v <= max {
        Ok(Duration::from_secs_f64(v))
    } else {
        Err(format!("--{name} {v}: must lie in (0, {max}] s"))
    }
}

fn settings(args: &Args, c: &Controller) -> Result<ExciteSettings, String> {
    let limit = c.params.voltage_limit_v;
    let v = args.max_voltage.unwrap_or(limit.min(10.0));
    if !(v.is_finite() && v > 0.0 && v <= limit) {
        return Err(format!(
            "--max-voltage {v}: must lie in (0, voltage_limit_v = {limit}] V"
        ));
    }
    for (name, x) in [
        ("max-travel-rad", args.max_travel_rad),
        ("max-velocity-radps", args.max_velocity_radps),
    ] {
        if !(x.is_finite() && x > 0.0) {
            return Err(format!("--{name} {x}: must be > 0"));
        }
    }
    seconds("excite-s", args.excite_s, 60.0)?;
    let mut s = ExciteSettings::new(c.params.sigma_s, v);
    s.max_travel_rad = args.max_travel_rad;
    s.max_velocity_radps = args.max_velocity_radps;
    s.excite_s = args.excite_s;
    s.voltage_limit_v = limit;
    s.test_limits = args.test_limits;
    Ok(s)
}

fn run(args: &Args) -> Result<u8, String> {
    let c = Controller::load(args.params_file.as_deref())?;
    if let Some(bag) = &args.bag {
        let samples = read_bag(bag, &args.topic)?;
        let findings = listen_findings(&samples, &c.params.joint_names, c.params.sigma_s);
        report(args, &findings, samples.len(), None);
        return Ok(exit_status(&findings) as u8);
    }
    let listen = seconds("listen-s", args.listen_s, 3600.0)?;
    let discovery = seconds("discovery-timeout-s", args.discovery_timeout_s, 3600.0)?;
    let excite = args.excite.then(|| settings(args, &c)).transpose()?;
    shell::writable(&args.write_params)?;
    let stop = rodr_ros::install_shutdown_flag().map_err(|e| e.to_string())?;
    realtime(args.realtime_priority, args.quiet || args.json);
    let mut live = Live::join(stop.clone())?;
    let controller_qos = rodr_ros::input_qos::reader_qos(&c.values)?;
    let found = live.publishers(discovery, &controller_qos);
    if found.is_empty() {
        return Err(format!(
            "no /joint_states publisher on this domain within {} s (is the driver running, with the same ROS_DOMAIN_ID?)",
            args.discovery_timeout_s
        ));
    }
    let samples = live.listen(listen, args.quiet || args.json)?;
    let mut findings = vec![publishers_finding(&found, &c.reliability())];
    findings.extend(listen_findings(
        &samples,
        &c.params.joint_names,
        c.params.sigma_s,
    ));
    let mut excited = None;
    let mut signal = false;
    if let Some(s) = excite {
        if overall(&findings) == Verdict::Fail {
            findings.push(Finding::new(
                "excitation",
                Verdict::Fail,
                "not started: the listening checks failed (fix them first)".to_owned(),
            ));
        } else {
            let (e, ended) = run_excitation(&mut live, s, &c, discovery, args)?;
            // A joint at rest while listening had its velocity checked by the probes.
            if e.findings
                .iter()
                .any(|f| f.check == "velocity" && f.verdict == Verdict::Pass)
            {
                findings.retain(|f| f.check != driver_check::values::AT_REST);
            }
            signal = ended == Some(Ended::Signal);
            findings.extend(ended_finding(ended));
            findings.extend(e.findings.iter().cloned());
            excited = Some(e);
        }
    }
    report(args, &findings, samples.len(), excited.as_ref());
    if let Some(path) = &args.write_params {
        write_params(path, &c, &found, &samples, excited.as_ref())?;
    }
    if signal {
        return Ok(130);
    }
    Ok(exit_status(&findings) as u8)
}

/// Before DDS starts, so its threads inherit it: SCHED_FIFO at `priority` (when not 0) and 1 ns
/// timer slack; what the system refuses is a warning, and the check goes on without it.
fn realtime(priority: u8, quiet: bool) {
    use rodr_ros::realtime::{ApplyRealtime, RealtimeSettings};
    let s = RealtimeSettings {
        priority,
        ..RealtimeSettings::default()
    };
    let results = s
        .apply_to_process()
        .into_iter()
        .chain(s.apply_to_loop_thread());
    for r in results {
        match r {
            Ok(done) if !quiet => eprintln!("rodr-driver-check: {done}"),
            Ok(_) => {}
            Err(why) => eprintln!("rodr-driver-check: warning: {why}"),
        }
    }
}

fn run_excitation(
    live: &mut Live,
    s: ExciteSettings,
    c: &Controller,
    discovery: Duration,
    args: &Args,
) -> Result<(Excited, Option<Ended>), String> {
    let out = live.commands(discovery)?;
    let mut ex = Exciter::new(s);
    let map = JointMap::new(&c.params.joint_names);
    let ended = live
        .excite(&mut ex, &map, &out, args.quiet || args.json)
        .err();
    if let Some(path) = &args.excitation_csv {
        std::fs::write(path, driver_check::exciter::csv(ex.log()))
            .map_err(|e| format!("--excitation-csv {}: {e}", path.display()))?;
    }
    Ok((analyse(&ex, &c.nominal()), ended))
}

fn ended_finding(ended: Option<Ended>) -> Option<Finding> {
    let detail = match ended? {
        Ended::Signal => "stopped by a signal: 0 V sent".to_owned(),
        Ended::DriverSilent => "the driver stopped publishing joint states: 0 V sent".to_owned(),
        Ended::Failed(why) => format!("{why}: 0 V sent"),
    };
    Some(Finding::new("excitation", Verdict::Fail, detail))
}

fn report(args: &Args, findings: &[Finding], samples: usize, excited: Option<&Excited>) {
    if args.json {
        let line = serde_json::json!({
            "verdict": overall(findings),
            "samples": samples,
            "findings": findings,
            "excited": excited,
        });
        println!("{line}");
    } else {
        println!("{samples} joint states");
        for f in findings {
            println!("{:<5} {:<17} {}", f.verdict.name(), f.check, f.detail);
        }
    }
}

fn write_params(
    path: &PathBuf,
    c: &Controller,
    found: &[shell::live::FoundPublisher],
    samples: &[Received],
    excited: Option<&Excited>,
) -> Result<(), String> {
    let s = c.params.sigma_s;
    let best_effort = found.iter().filter(|p| p.best_effort).count();
    let mut choices: Vec<_> = [
        qos_choice(found.len(), best_effort),
        timeout_choice(samples, s),
    ]
    .into_iter()
    .flatten()
    .collect();
    let mut notes = Vec::new();
    if let Some(e) = excited {
        choices.extend(contract_choices(e, s));
        notes = nominal_notes(e);
    }
    let header = "Written by rodr-driver-check: the controller parameters that fit the driver it measured.\n\
                  Give it to launch_scripts/hardware.sh --params-file; the comments say which measurement chose each value.";
    let text = render(&c.values, &choices, &notes, header);
    std::fs::write(path, text).map_err(|e| format!("--write-params {}: {e}", path.display()))
}

/// The recorded joint states, each with its receive time.
fn read_bag(path: &PathBuf, topic: &str) -> Result<Vec<Received>, String> {
    let bag = bags::Bag::open(path).map_err(|e| e.to_string())?;
    if bag.channel(topic).is_none() {
        return Err(format!("{}: no topic {topic}", path.display()));
    }
    let mut out = Vec::new();
    for m in bag.messages_on(&[topic]).map_err(|e| e.to_string())? {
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
