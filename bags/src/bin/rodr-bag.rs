//! `rodr-bag`: inspect, export and plot rodr bags (DESIGN.md, `bags`).
//!
//! Offline subcommands: `info`, `export --csv`, `plot`. `report`, `record`, `play` and `replay`
//! are not implemented yet (exit status 2).

use std::ffi::OsString;
use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;

use bags::info::BagInfo;
use bags::run::RunTopics;
use bags::{Bag, BagError};
use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

#[derive(Parser, Debug)]
#[command(
    name = "rodr-bag",
    version,
    about = "Inspect, export and plot rodr MCAP bags"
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
    /// Run summary of a bag (not yet implemented).
    Report {
        #[arg(trailing_var_arg = true, allow_hyphen_values = true)]
        args: Vec<OsString>,
    },
    /// Record topics over DDS (not yet implemented).
    Record {
        #[arg(trailing_var_arg = true, allow_hyphen_values = true)]
        args: Vec<OsString>,
    },
    /// Play a bag over DDS (not yet implemented).
    Play {
        #[arg(trailing_var_arg = true, allow_hyphen_values = true)]
        args: Vec<OsString>,
    },
    /// Feed recorded inputs to the controller and compare outputs (not yet implemented).
    Replay {
        #[arg(trailing_var_arg = true, allow_hyphen_values = true)]
        args: Vec<OsString>,
    },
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

/// Opens a bag tolerantly, warning on stderr about any damage.
fn open(path: &PathBuf, quiet: bool) -> Result<Bag, BagError> {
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

fn run(cli: Cli) -> Result<ExitCode, BagError> {
    let quiet = cli.quiet;
    match cli.command {
        Command::Info { bag, json } => {
            let b = open(&bag, quiet)?;
            let info = BagInfo::of(&b);
            if json {
                let s = serde_json::to_string(&info)
                    .map_err(|e| BagError::MissingData(format!("JSON: {e}")))?;
                println!("{s}");
            } else {
                print!("{}", info.to_text());
            }
        }
        Command::Export { bag, csv } => {
            let b = open(&bag, quiet)?;
            let pb = progress_bar(quiet, b.message_count(), "exporting", false);
            let files = bags::export::export_csv(&b, &csv, &mut |done, total| {
                pb.set_length(total);
                pb.set_position(done);
            })?;
            pb.finish_and_clear();
            for f in files {
                println!("{}", f.display());
            }
        }
        Command::Plot {
            bag,
            output,
            link_lengths,
            joint_states,
            reference,
            motor_voltages,
        } => {
            let b = open(&bag, quiet)?;
            let topics = RunTopics {
                joint_states,
                motor_voltages,
                reference,
            };
            let out = bags::plot::plot_bag(&b, &output, &topics, link_lengths)?;
            for (name, why) in &out.skipped {
                eprintln!("warning: {name} not drawn: {why}");
            }
            for f in out.written {
                println!("{}", f.display());
            }
        }
        Command::Report { .. }
        | Command::Record { .. }
        | Command::Play { .. }
        | Command::Replay { .. } => {
            eprintln!("rodr-bag: not yet implemented");
            return Ok(ExitCode::from(2));
        }
    }
    Ok(ExitCode::SUCCESS)
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("rodr-bag: error: {e}");
            ExitCode::FAILURE
        }
    }
}
