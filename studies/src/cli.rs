//! `rodr-study STUDY.yaml --out DIR`: exit 0 when the study ran (failed rows are data),
//! 2 for a bad command line or study file, 1 when writing the outputs failed.

use crate::{grid, output, plots, run, study_file, table};
use clap::Parser;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Runs a grid or Monte-Carlo study of offline closed-loop runs in parallel.
#[derive(Debug, Parser)]
#[command(name = "rodr-study")]
struct Args {
    /// The study file (YAML; see studies/studies/ for examples).
    study: PathBuf,
    /// Output directory (created): rows.csv, rows.jsonl, timing.csv, PNG plots.
    #[arg(long, value_name = "DIR", required_unless_present = "check")]
    out: Option<PathBuf>,
    /// Worker threads (0 = one per core).
    #[arg(long, default_value_t = 0)]
    threads: usize,
    /// No progress bar (it is also hidden when stderr is not a terminal).
    #[arg(long)]
    quiet: bool,
    /// Do not draw the PNG plots.
    #[arg(long)]
    no_plots: bool,
    /// Check the study file and every run's parameters, print the run count, run nothing.
    #[arg(long)]
    check: bool,
}

/// The exit code of a failure.
#[derive(Debug)]
enum Fail {
    /// Bad input: exit 2.
    Input(String),
    /// Output or run-time failure: exit 1.
    Output(String),
}

pub fn main(argv: &[String]) -> i32 {
    let args = match Args::try_parse_from(argv) {
        Ok(a) => a,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return code;
        }
    };
    match run_study(&args) {
        Ok(()) => 0,
        Err(Fail::Input(m)) => {
            eprintln!("{m}");
            2
        }
        Err(Fail::Output(m)) => {
            eprintln!("rodr-study: {m}");
            1
        }
    }
}

/// Reads, parses and checks the study and every run; errors start with the file name.
fn load(path: &Path) -> Result<(study_file::Study, Vec<run::Job>), Fail> {
    let shown = path.display();
    let text = std::fs::read_to_string(path).map_err(|e| Fail::Input(format!("{shown}: {e}")))?;
    let stem = path
        .file_stem()
        .map_or("study".into(), |s| s.to_string_lossy());
    let study =
        study_file::parse(&text, &stem).map_err(|e| Fail::Input(format!("{shown}: {e}")))?;
    let jobs = run::jobs(grid::expand(&study), &study)
        .map_err(|e| Fail::Input(format!("{shown}: {e}")))?;
    Ok((study, jobs))
}

fn progress(n: usize, quiet: bool) -> ProgressBar {
    if quiet || !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::with_draw_target(Some(n as u64), ProgressDrawTarget::stderr());
    if let Ok(style) =
        ProgressStyle::with_template("{bar:40} {pos}/{len} runs  {elapsed_precise} (eta {eta})")
    {
        bar.set_style(style);
    }
    bar
}

fn run_study(args: &Args) -> Result<(), Fail> {
    let (study, jobs) = load(&args.study)?;
    if args.check {
        let line = format!(
            "{}: study {}: {} runs, all valid\n",
            args.study.display(),
            study.name,
            jobs.len()
        );
        let _ = std::io::stdout().lock().write_all(line.as_bytes());
        return Ok(());
    }
    let out = args
        .out
        .as_deref()
        .ok_or_else(|| Fail::Input("--out DIR is required".into()))?;
    std::fs::create_dir_all(out)
        .map_err(|e| Fail::Output(format!("cannot create {}: {e}", out.display())))?;
    let started = Instant::now();
    let bar = progress(jobs.len(), args.quiet);
    let outcomes = run::run_all(&jobs, args.threads, || bar.inc(1)).map_err(Fail::Output)?;
    bar.finish_and_clear();
    let wall = started.elapsed().as_secs_f64();
    output::write_rows(out, &jobs, &outcomes).map_err(Fail::Output)?;
    let [ok, not_settled, chattering, diverged, failed] = output::status_counts(&outcomes);
    let mut text = format!(
        "study {}: {} runs in {wall:.2} s ({} threads): {ok} ok, {not_settled} not settled, \
         {chattering} chattering, {diverged} diverged, {failed} failed\n",
        study.name,
        jobs.len(),
        rayon_threads(args.threads)
    );
    text.push_str(&table::render(&study, &jobs, &outcomes));
    text.push_str(&format!("rows: {}\n", out.join("rows.csv").display()));
    if !args.no_plots {
        let files = plots::plot_all(out, &study, &jobs, &outcomes).map_err(Fail::Output)?;
        for f in files {
            text.push_str(&format!("plot: {}\n", f.display()));
        }
    }
    // A closed stdout (`| head`) is not an error of the study: the outputs are written.
    let _ = std::io::stdout().lock().write_all(text.as_bytes());
    Ok(())
}

fn rayon_threads(requested: usize) -> usize {
    if requested == 0 {
        std::thread::available_parallelism().map_or(1, |n| n.get())
    } else {
        requested
    }
}
