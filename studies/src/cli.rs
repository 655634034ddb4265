//! `rodr-study STUDY.yaml --out DIR`: exit 0 when the study ran (failed rows are data),
//! 2 for a bad command line or study file, 1 when writing the outputs failed.

use crate::{grid, output, plots, run, shard, study_file, table};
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
    /// Run only shard K of N (rows ⌊n·K/N⌋ to ⌊n·(K+1)/N⌋, the same on any machine) and write
    /// its manifest beside its rows; `rodr-study merge` joins the shards (no plots per shard).
    #[arg(long, value_name = "K/N")]
    shard: Option<String>,
}

/// `rodr-study merge DIR... --out DIR`: the shards of one study joined into its outputs.
#[derive(Debug, Parser)]
#[command(name = "rodr-study merge")]
struct MergeArgs {
    /// The shards' output directories (each with shard.json and outcomes.jsonl).
    #[arg(required = true)]
    shards: Vec<PathBuf>,
    /// Output directory (created): the whole study's rows.csv, rows.jsonl, timing.csv, plots.
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// Do not draw the PNG plots.
    #[arg(long)]
    no_plots: bool,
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
    let result = if argv.get(1).map(String::as_str) == Some("merge") {
        match MergeArgs::try_parse_from(&argv[1..]) {
            Ok(a) => merge(&a),
            Err(e) => return clap_exit(&e),
        }
    } else {
        match Args::try_parse_from(argv) {
            Ok(a) => run_study(&a),
            Err(e) => return clap_exit(&e),
        }
    };
    match result {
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

/// clap's own exit: 0 for --help and --version, 2 for a usage error.
fn clap_exit(e: &clap::Error) -> i32 {
    let code = if e.use_stderr() { 2 } else { 0 };
    let _ = e.print();
    code
}

/// Reads, parses and checks the study and every run; errors start with the file name.
/// Returns the study, its jobs and the file's text.
fn load(path: &Path) -> Result<(study_file::Study, Vec<run::Job>, String), Fail> {
    let shown = path.display();
    let text = std::fs::read_to_string(path).map_err(|e| Fail::Input(format!("{shown}: {e}")))?;
    let stem = path
        .file_stem()
        .map_or("study".into(), |s| s.to_string_lossy());
    let (study, jobs) =
        parse_study(&text, &stem).map_err(|e| Fail::Input(format!("{shown}: {e}")))?;
    Ok((study, jobs, text))
}

fn parse_study(text: &str, name: &str) -> Result<(study_file::Study, Vec<run::Job>), String> {
    let study = study_file::parse(text, name).map_err(|e| e.to_string())?;
    let jobs = run::jobs(grid::expand(&study), &study).map_err(|e| e.to_string())?;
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
    let (study, jobs, text) = load(&args.study)?;
    let shard = match &args.shard {
        Some(s) => Some(shard::ShardSpec::parse(s).map_err(Fail::Input)?),
        None => None,
    };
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
    let all_rows = jobs.len();
    let range = shard.map_or(0..all_rows, |s| s.range(all_rows));
    let jobs = &jobs[range.clone()];
    let bar = progress(jobs.len(), args.quiet);
    let outcomes = run::run_all(jobs, args.threads, || bar.inc(1)).map_err(Fail::Output)?;
    bar.finish_and_clear();
    let wall = started.elapsed().as_secs_f64();
    output::write_rows(out, jobs, &outcomes).map_err(Fail::Output)?;
    if let Some(s) = shard {
        let manifest = shard::Manifest {
            tool: shard::tool(),
            study_name: study.name.clone(),
            study_text: text,
            shard: s.k,
            shards: s.n,
            rows: all_rows,
            first_row: range.start,
            end_row: range.end,
        };
        shard::write_shard(out, &manifest, &outcomes).map_err(Fail::Output)?;
    }
    let [ok, not_settled, chattering, diverged, failed] = output::status_counts(&outcomes);
    let mut text = format!(
        "study {}: {} runs in {wall:.2} s ({} threads): {ok} ok, {not_settled} not settled, \
         {chattering} chattering, {diverged} diverged, {failed} failed\n",
        study.name,
        jobs.len(),
        rayon_threads(args.threads)
    );
    if let Some(s) = shard {
        text.push_str(&format!(
            "shard {}/{}: rows {}..{} of {all_rows}; merge the shards with `rodr-study merge`\n",
            s.k, s.n, range.start, range.end
        ));
    }
    let plots = !args.no_plots && shard.is_none();
    text.push_str(&report(out, &study, jobs, &outcomes, plots)?);
    // A closed stdout (`| head`) is not an error of the study: the outputs are written.
    let _ = std::io::stdout().lock().write_all(text.as_bytes());
    Ok(())
}

/// The table, the rows' path and (with `plots`) the plots drawn, as printed.
fn report(
    out: &Path,
    study: &study_file::Study,
    jobs: &[run::Job],
    outcomes: &[run::Outcome],
    plots: bool,
) -> Result<String, Fail> {
    let mut text = table::render(study, jobs, outcomes);
    text.push_str(&format!("rows: {}\n", out.join("rows.csv").display()));
    if plots {
        let files = plots::plot_all(out, study, jobs, outcomes).map_err(Fail::Output)?;
        for f in files {
            text.push_str(&format!("plot: {}\n", f.display()));
        }
    }
    Ok(text)
}

/// `rodr-study merge`: everything checked before the output directory is touched.
fn merge(args: &MergeArgs) -> Result<(), Fail> {
    let (name, study_text, outcomes) = shard::read_shards(&args.shards).map_err(Fail::Input)?;
    let (study, jobs) = parse_study(&study_text, &name)
        .map_err(|e| Fail::Input(format!("the shards' study file: {e}")))?;
    if jobs.len() != outcomes.len() {
        return Err(Fail::Input(format!(
            "the shards hold {} rows, their study expands to {}: not this build's study",
            outcomes.len(),
            jobs.len()
        )));
    }
    let out = &args.out;
    std::fs::create_dir_all(out)
        .map_err(|e| Fail::Output(format!("cannot create {}: {e}", out.display())))?;
    output::write_rows(out, &jobs, &outcomes).map_err(Fail::Output)?;
    let [ok, not_settled, chattering, diverged, failed] = output::status_counts(&outcomes);
    let mut text = format!(
        "study {}: {} runs merged from {} shards: {ok} ok, {not_settled} not settled, \
         {chattering} chattering, {diverged} diverged, {failed} failed\n",
        study.name,
        jobs.len(),
        args.shards.len()
    );
    text.push_str(&report(out, &study, &jobs, &outcomes, !args.no_plots)?);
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
