//! `rodr-bag`: record, play, inspect, export, plot, report and replay rodr bags (DESIGN.md,
//! `bags`): the offline subcommands are the `bags` library's, `record` and `play` this crate's.
//!
//! Offline subcommands: `info`, `export --csv`, `plot`, `report`, `replay`; over DDS:
//! `record`, `play`. Exit status: 0 done, 1 an error (a replay mismatch, a report on a bag
//! that lost data, a recording with no message), 2 bad arguments.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Duration;

use bags::info::BagInfo;
use bags::replay::ReplayOptions;
use bags::report::ReportOptions;
use bags::run::RunTopics;
use bags::{Bag, BagError, Compression};
use clap::{Args, Parser, Subcommand};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rodr_bag::play::PlayOptions;
use rodr_bag::record::{RecordOptions, Recorder};
use rodr_bag::RodrBagError;
use rodr_ros::RosError;

#[derive(Parser, Debug)]
#[command(
    name = "rodr-bag",
    version,
    about = "Record, play, inspect, export, plot, report and replay rodr MCAP bags"
)]
struct Cli {
    /// No progress bars.
    #[arg(long, short, global = true)]
    quiet: bool,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Topics, types, counts, duration, rates and the recorded metadata.
    Info {
        /// A .mcap file or a rosbag2 directory.
        bag: PathBuf,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
    /// One CSV file per topic.
    Export {
        /// A .mcap file or a rosbag2 directory.
        bag: PathBuf,
        /// Directory for the CSV files.
        #[arg(long, value_name = "DIR")]
        csv: PathBuf,
    },
    /// The paper's figures 2-4 as PNG.
    Plot {
        /// A .mcap file or a rosbag2 directory.
        bag: PathBuf,
        /// Directory for the figures.
        #[arg(short, long, value_name = "DIR")]
        output: PathBuf,
        /// Link lengths l1,l2 in m (default: the bag's metadata, else 1,1).
        #[arg(long, value_name = "L1,L2", value_parser = parse_pair)]
        link_lengths: Option<[f64; 2]>,
        /// Joint state topic.
        #[arg(long, default_value = bags::topics::JOINT_STATES)]
        joint_states: String,
        /// Reference topic.
        #[arg(long, default_value = bags::topics::REFERENCE)]
        reference: String,
        /// Motor voltage topic.
        #[arg(long, default_value = bags::topics::MOTOR_VOLTAGES)]
        motor_voltages: String,
    },
    /// The run summary of DESIGN.md from a recorded run (the offline runner's code).
    Report {
        /// A .mcap file or a rosbag2 directory.
        bag: PathBuf,
        /// One JSON line instead of text.
        #[arg(long)]
        json: bool,
        /// Scenario name (default: the recording's, else "recorded").
        #[arg(long)]
        scenario: Option<String>,
        /// The controller node whose recorded parameters to use.
        #[arg(long, default_value = bags::params::CONTROLLER_NODE)]
        controller_node: String,
        /// The plant node whose recorded parameters to use.
        #[arg(long, default_value = bags::params::PLANT_NODE)]
        plant_node: String,
        /// Real time: how long the plant may run on after the controller's last reference
        /// before the rest counts as lost data (exit 1), s.
        #[arg(long, value_name = "S", default_value_t = bags::report::UNANSWERED_TAIL_S)]
        unanswered_tail: f64,
    },
    /// Runs side by side, as the paper's Simulation 3: the table of the run summaries' figures
    /// and each law's step cost, and figs. 7 (error norms, log scale) and 8 (motor voltages).
    Compare {
        /// Bags (.mcap files or rosbag2 directories) or summary files (JSON lines, as
        /// `rodr-offline --json` and `rodr-bag report --json` print them).
        runs: Vec<PathBuf>,
        /// Also run a scenario offline, in this process (repeatable): paper-sim1, paper-sim2 or
        /// paper-sim3, optionally with another law as SCENARIO:LAW (rodr, rtomndr, pd) and
        /// options SCENARIO:LAW:lag,qpos=K (every law told the armature's lag; RODR's Q
        /// position entries × K).
        #[arg(long, value_name = "SCENARIO[:LAW[:OPTIONS]]")]
        offline: Vec<String>,
        /// Duration of the offline runs, s (default: the scenario's, 40 s).
        #[arg(long)]
        duration: Option<f64>,
        /// Directory for figs. 7-8 (without it no figure is drawn).
        #[arg(short, long, value_name = "DIR")]
        output: Option<PathBuf>,
        /// One JSON line per run instead of the table.
        #[arg(long)]
        json: bool,
    },
    /// Record topics over DDS into an MCAP bag (SIGINT/SIGTERM finish the file).
    ///
    /// Default topics: /joint_states, /motor_voltages, /clock, /rodr_controller/reference,
    /// /parameter_events, /rosout. The parameters of /rodr_controller and /arm_plant_sim are
    /// stored as metadata when the nodes answer. Lockstep: start the recorder before the plant
    /// and give the plant `-p wait_for_readers:=2` (the controller's and the recorder's
    /// /joint_states readers), so no sample is missed. At the end one JSON line with the counts
    /// per topic goes to stdout. ROS arguments go last: `--ros-args --enclave /rodr/rodr_bag`
    /// (SROS2 with ROS_SECURITY_ENABLE=true; a bad enclave exits 2 before DDS or the bag exist).
    Record(RecordArgs),
    /// Play a bag over DDS with its recorded timing.
    ///
    /// ROS arguments go last: `--ros-args --enclave /rodr/rodr_bag_player` (SROS2 with
    /// ROS_SECURITY_ENABLE=true; a bad enclave exits 2 before DDS exists; the enclave must grant
    /// publishing the played topics).
    Play(PlayArgs),
    /// Feed a lockstep recording's joint states to a fresh controller and compare its commands
    /// with the recorded ones bit for bit (exit 1 on a mismatch).
    Replay {
        /// A .mcap file or a rosbag2 directory.
        bag: PathBuf,
        /// One JSON line instead of text.
        #[arg(long)]
        json: bool,
        /// The controller node whose recorded parameters and parameter events to use.
        #[arg(long, default_value = bags::params::CONTROLLER_NODE)]
        controller_node: String,
    },
}

/// `rodr-bag record`'s options.
#[derive(Args, Debug)]
struct RecordArgs {
    /// The bag file to write (with --max-bag-size or --max-bag-duration: the bag directory).
    #[arg(short, long)]
    output: PathBuf,
    /// Topics to record instead of the defaults; relative names are resolved as ROS 2 does
    /// (`joint_states` is /joint_states). A recording with no message at all exits 1.
    #[arg(long, num_args = 1..)]
    topics: Vec<String>,
    /// Also record every other topic that appears and whose type rodr's msgs knows.
    #[arg(long)]
    all: bool,
    /// Nodes whose parameters to store (default: /rodr_controller /arm_plant_sim).
    #[arg(long, num_args = 1.., value_name = "NODE")]
    parameters_of: Vec<String>,
    /// Scenario name stored in the `recording` metadata (report shows it).
    #[arg(long)]
    scenario: Option<String>,
    /// Chunk compression.
    #[arg(long, default_value = "zstd", value_parser = ["zstd", "lz4", "none"])]
    compression: String,
    /// Stop after this many seconds.
    #[arg(long, value_name = "S")]
    max_duration: Option<f64>,
    /// Replace the output file if it exists (else an existing file is refused).
    #[arg(long)]
    overwrite: bool,
    /// Split the recording: write a rosbag2 directory (-o DIR: DIR_0.mcap, DIR_1.mcap, ...
    /// and metadata.yaml, read as one bag by every rodr-bag command, ros2 bag and rosbags)
    /// and start the next file once one holds this many bytes (at least 65536). Keeps the
    /// recorder's memory flat over long runs.
    #[arg(long, value_name = "BYTES")]
    max_bag_size: Option<u64>,
    /// Split the recording (as --max-bag-size) once a file's messages span this many
    /// seconds (at least 1).
    #[arg(long, value_name = "S")]
    max_bag_duration: Option<f64>,
    /// History depth of each topic's reader: how many samples may arrive while the recorder
    /// is not taking before one is lost (4,096: 1.4 s at 3,000 samples/s), and most of its
    /// memory (RustDDS keeps that many taken samples per topic and the receive buffers they
    /// share: about 2 MB per 1,000 in lockstep).
    #[arg(long, default_value_t = rodr_bag::record::READER_DEPTH, value_name = "N")]
    reader_depth: usize,
}

/// `rodr-bag play`'s options.
#[derive(Args, Debug)]
struct PlayArgs {
    /// A .mcap file or a rosbag2 directory.
    bag: PathBuf,
    /// Playback rate (2 = twice as fast).
    #[arg(long, default_value_t = 1.0)]
    rate: f64,
    /// Start again at the end, until interrupted.
    #[arg(long = "loop")]
    repeat: bool,
    /// Topics to play (default: all).
    #[arg(long, num_args = 1..)]
    topics: Vec<String>,
    /// Skip the first S seconds of the bag (an offset past its end is refused).
    #[arg(long, default_value_t = 0.0, value_name = "S")]
    start_offset: f64,
    /// Publish /clock from the bag time at HZ (default 40 when given without a value).
    #[arg(long, num_args = 0..=1, default_missing_value = "40", value_name = "HZ")]
    clock: Option<f64>,
    /// Remap a topic: -r old:=new (repeatable).
    #[arg(short = 'r', long = "remap", value_name = "OLD:=NEW")]
    remap: Vec<String>,
    /// Before the first message, wait until each played topic has N matched readers (the
    /// --topics given; without --topics every topic but /rosout, /parameter_events, /clock).
    #[arg(long, default_value_t = 0, value_name = "N")]
    wait_for_readers: usize,
    /// How long to wait for them.
    #[arg(long, default_value_t = 30.0, value_name = "S")]
    wait_timeout: f64,
    /// Sleep this long before the first message.
    #[arg(long, default_value_t = 0.0, value_name = "S")]
    delay: f64,
}

fn parse_pair(s: &str) -> Result<[f64; 2], String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|p| p.trim().parse::<f64>().map_err(|e| format!("{p}: {e}")))
        .collect::<Result<_, _>>()?;
    match v.as_slice() {
        [a, b] if *a > 0.0 && *b > 0.0 && a.is_finite() && b.is_finite() => Ok([*a, *b]),
        _ => Err("expected two positive numbers, e.g. 1,1".to_owned()),
    }
}

fn progress_bar(quiet: bool, len: u64, msg: &'static str, bytes: bool) -> ProgressBar {
    if quiet || !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let pb = ProgressBar::with_draw_target(Some(len), ProgressDrawTarget::stderr());
    let template = if bytes {
        "{msg} [{bar:40}] {bytes}/{total_bytes} ({eta})"
    } else {
        "{msg} [{bar:40}] {pos}/{len} ({eta})"
    };
    if let Ok(style) = ProgressStyle::with_template(template) {
        pb.set_style(style.progress_chars("=> "));
    }
    pb.set_message(msg);
    pb
}

/// `compare`: gathers the runs, prints the table (or JSON lines), draws figs. 7-8.
fn compare(
    paths: &[PathBuf],
    offline: &[String],
    duration: Option<f64>,
    output: Option<&std::path::Path>,
    json: bool,
    quiet: bool,
) -> Result<(), RodrBagError> {
    use bags::compare;
    if paths.is_empty() && offline.is_empty() {
        return Err(RodrBagError::usage(
            "compare: give at least one RUN (bag or summary file) or --offline SCENARIO".into(),
        ));
    }
    let mut runs = Vec::new();
    for p in paths {
        if compare::is_summary_file(p) {
            runs.extend(compare::from_summary_file(p)?);
        } else {
            let b = open(p, quiet)?;
            let label = p.file_stem().map_or_else(
                || p.display().to_string(),
                |s| s.to_string_lossy().into_owned(),
            );
            runs.push(compare::from_bag(&b, label, &ReportOptions::default())?);
        }
    }
    for spec in offline {
        runs.push(compare::from_offline(
            &compare::OfflineSpec::parse(spec)?,
            duration,
        )?);
    }
    if json {
        print!("{}", compare::json_lines(&runs)?);
    } else {
        print!("{}", compare::table_text(&runs));
    }
    if let Some(dir) = output {
        for f in compare::plot_comparison(&runs, dir)? {
            eprintln!("wrote {}", f.display());
        }
    }
    Ok(())
}

/// Opens a bag tolerantly, warning on stderr about any damage.
fn open(path: &PathBuf, quiet: bool) -> Result<Bag, RodrBagError> {
    let pb = progress_bar(quiet, 0, "reading", true);
    let bag = Bag::open_with(path, &mut |done, total| {
        pb.set_length(total);
        pb.set_position(done);
    })?;
    pb.finish_and_clear();
    for d in bag.damage() {
        eprintln!("warning: {d}");
    }
    if !bag.damage().is_empty() {
        eprintln!(
            "warning: continuing with the {} readable messages",
            bag.message_count()
        );
    }
    Ok(bag)
}

fn run(cli: Cli, ros_args: Vec<String>) -> Result<ExitCode, RodrBagError> {
    let quiet = cli.quiet;
    if !ros_args.is_empty() && !matches!(cli.command, Command::Record(_) | Command::Play(_)) {
        return Err(RodrBagError::usage(
            "--ros-args: only `rodr-bag record` and `rodr-bag play` take ROS arguments".to_owned(),
        ));
    }
    match cli.command {
        Command::Info { bag, json } => info(&bag, json, quiet),
        Command::Export { bag, csv } => export(&bag, &csv, quiet),
        Command::Plot {
            bag,
            output,
            link_lengths,
            joint_states,
            reference,
            motor_voltages,
        } => {
            let topics = RunTopics {
                joint_states,
                motor_voltages,
                reference,
            };
            plot(&bag, &output, &topics, link_lengths, quiet)
        }
        Command::Compare {
            runs,
            offline,
            duration,
            output,
            json,
        } => {
            compare(&runs, &offline, duration, output.as_deref(), json, quiet)?;
            Ok(ExitCode::SUCCESS)
        }
        Command::Report {
            bag,
            json,
            scenario,
            controller_node,
            plant_node,
            unanswered_tail,
        } => {
            if !(unanswered_tail.is_finite() && unanswered_tail >= 0.0) {
                return Err(RodrBagError::usage(format!(
                    "--unanswered-tail {unanswered_tail}: a number of seconds >= 0"
                )));
            }
            let opts = ReportOptions {
                controller_node,
                plant_node,
                scenario,
                unanswered_tail_s: unanswered_tail,
                ..ReportOptions::default()
            };
            report(&bag, &opts, json, quiet)
        }
        Command::Record(args) => record(args, ros_args),
        Command::Play(args) => play(args, ros_args, quiet),
        Command::Replay {
            bag,
            json,
            controller_node,
        } => {
            let opts = ReplayOptions {
                controller_node,
                ..ReplayOptions::default()
            };
            replay(&bag, &opts, json, quiet)
        }
    }
}

/// The progress callback that drives `pb`.
fn show_on(pb: &ProgressBar) -> impl FnMut(u64, u64) + '_ {
    |done, total| {
        pb.set_length(total);
        pb.set_position(done);
    }
}

fn info(bag: &PathBuf, json: bool, quiet: bool) -> Result<ExitCode, RodrBagError> {
    let b = open(bag, quiet)?;
    let info = BagInfo::of(&b);
    if json {
        println!("{}", to_json(&info)?);
    } else {
        print!("{}", info.to_text());
    }
    Ok(ExitCode::SUCCESS)
}

fn export(bag: &PathBuf, csv: &Path, quiet: bool) -> Result<ExitCode, RodrBagError> {
    let b = open(bag, quiet)?;
    let pb = progress_bar(quiet, b.message_count(), "exporting", false);
    let files = bags::export::export_csv(&b, csv, &mut show_on(&pb))?;
    pb.finish_and_clear();
    for f in files {
        println!("{}", f.display());
    }
    Ok(ExitCode::SUCCESS)
}

fn plot(
    bag: &PathBuf,
    output: &Path,
    topics: &RunTopics,
    link_lengths: Option<[f64; 2]>,
    quiet: bool,
) -> Result<ExitCode, RodrBagError> {
    let b = open(bag, quiet)?;
    let out = bags::plot::plot_bag(&b, output, topics, link_lengths)?;
    for (name, why) in &out.skipped {
        eprintln!("warning: {name} not drawn: {why}");
    }
    for f in out.written {
        println!("{}", f.display());
    }
    Ok(ExitCode::SUCCESS)
}

/// Exit 1 when the bag lost data (the figures may not be the run's).
fn report(
    bag: &PathBuf,
    opts: &ReportOptions,
    json: bool,
    quiet: bool,
) -> Result<ExitCode, RodrBagError> {
    let b = open(bag, quiet)?;
    let pb = progress_bar(quiet, b.message_count(), "reading", false);
    let r = bags::report::report(&b, opts, &mut show_on(&pb))?;
    pb.finish_and_clear();
    for w in &r.warnings {
        eprintln!("warning: {w}");
    }
    eprintln!("tracking measured {}", r.pairing.describe());
    if json {
        println!("{}", to_json(&r.summary)?);
    } else {
        println!("{}", r.summary);
    }
    if r.data_loss.is_empty() {
        return Ok(ExitCode::SUCCESS);
    }
    for l in &r.data_loss {
        eprintln!("rodr-bag: error: data lost: {l}");
    }
    eprintln!("rodr-bag: the figures above may not be the run's");
    Ok(ExitCode::FAILURE)
}

fn record(a: RecordArgs, ros_args: Vec<String>) -> Result<ExitCode, RodrBagError> {
    let mut opts = RecordOptions::new(a.output);
    opts.split = bags::split::SplitPolicy::new(a.max_bag_size, a.max_bag_duration)?;
    opts.reader_depth = a.reader_depth;
    opts.ros_args = ros_args;
    opts.overwrite = a.overwrite;
    opts.topics = a.topics;
    opts.all = a.all;
    if !a.parameters_of.is_empty() {
        opts.parameter_nodes = a.parameters_of;
    }
    opts.scenario = a.scenario;
    opts.compression = match a.compression.as_str() {
        "lz4" => Compression::Lz4,
        "none" => Compression::None,
        _ => Compression::Zstd,
    };
    let max = match a.max_duration {
        Some(s) if s.is_finite() && s > 0.0 => Some(Duration::from_secs_f64(s)),
        Some(s) => {
            return Err(RodrBagError::usage(format!(
                "--max-duration {s} must be finite and > 0"
            )))
        }
        None => None,
    };
    let stop = rodr_ros::install_shutdown_flag()?;
    let rec = Recorder::start(&opts)?;
    eprintln!(
        "recording {} to {} (stop with Ctrl-C)",
        rec.topics().join(", "),
        rec.path().display()
    );
    let summary = rec.run(&stop, max, &mut |line| eprintln!("{line}"))?;
    println!("{}", to_json(&summary)?);
    if let Some(why) = summary.nothing_recorded() {
        return Err(RodrBagError::NothingRecorded(why));
    }
    Ok(ExitCode::SUCCESS)
}

fn play(a: PlayArgs, ros_args: Vec<String>, quiet: bool) -> Result<ExitCode, RodrBagError> {
    let stop = rodr_ros::install_shutdown_flag()?;
    let b = open(&a.bag, quiet)?;
    let opts = PlayOptions {
        rate: a.rate,
        repeat: a.repeat,
        topics: a.topics,
        start_offset_s: a.start_offset,
        clock_hz: a.clock,
        remaps: a.remap,
        wait_for_readers: a.wait_for_readers,
        wait_timeout_s: a.wait_timeout,
        delay_s: a.delay,
        ros_args,
    };
    let pb = progress_bar(quiet, b.message_count(), "playing", false);
    let summary = rodr_bag::play::play(&b, &opts, &stop, &mut show_on(&pb), &mut |line| {
        pb.suspend(|| eprintln!("{line}"))
    })?;
    pb.finish_and_clear();
    println!("{}", to_json(&summary)?);
    Ok(ExitCode::SUCCESS)
}

/// Exit 1 unless the replay matched the recording bit for bit.
fn replay(
    bag: &PathBuf,
    opts: &ReplayOptions,
    json: bool,
    quiet: bool,
) -> Result<ExitCode, RodrBagError> {
    let b = open(bag, quiet)?;
    let pb = progress_bar(quiet, b.message_count(), "replaying", false);
    let out = bags::replay::replay(&b, opts, &mut show_on(&pb))?;
    pb.finish_and_clear();
    if json {
        println!("{}", to_json(&out)?);
    } else {
        println!("{out}");
    }
    Ok(if out.exact() {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    })
}

fn to_json<T: serde::Serialize>(v: &T) -> Result<String, RodrBagError> {
    serde_json::to_string(v).map_err(|e| BagError::MissingData(format!("JSON: {e}")).into())
}

/// Exit status of bad arguments (as clap's own usage errors).
const EXIT_USAGE: u8 = 2;

fn main() -> ExitCode {
    // `record ... --ros-args ...` (e.g. `--enclave /rodr/rodr_bag`): everything from the first
    // `--ros-args` on is ROS's, as rcl nodes take it.
    let (argv, ros_args) = rodr_ros::ros_args::split_at_ros_args(std::env::args().collect());
    let cli = Cli::parse_from(argv);
    match run(cli, ros_args) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("rodr-bag: error: {e}");
            match e {
                RodrBagError::Bag(BagError::Usage(_))
                | RodrBagError::Ros(
                    RosError::Security(_) | RosError::Args(_) | RosError::Env { .. },
                ) => ExitCode::from(EXIT_USAGE),
                _ => ExitCode::FAILURE,
            }
        }
    }
}
