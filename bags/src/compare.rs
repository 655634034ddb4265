//! `rodr-bag compare`: runs side by side, as the paper's Simulation 3 compares RODR with
//! RTOMNDR (section 6, figures 7-8).
//!
//! A run comes from a bag (its report, [`crate::report`], and its figures' series,
//! [`RunFigures`]), from a summary file (JSON lines of [`RunSummary`], as
//! `rodr-offline --json` and `rodr-bag report --json` print them: no series, so no
//! curve), or from the offline runner (`--offline SCENARIO`, with its series). The table has
//! the run summary's figures and the law's step cost; the figures are
//! - fig. 7: the end-point error norms of every run with a series on one log plot;
//! - fig. 8: the motor voltages of every run with a series, one panel per motor (the paper's
//!   fig. 8 is RTOMNDR's voltages; its fig. 4, RODR's, is overlaid).
//!
//! The step cost is measured here, on this machine: the law the run used (its recorded or given
//! parameters) answers 20,000 samples along its own desired trajectory, best of three passes.
//! A summary file names only the law and σ, so its cost is that of the law with default
//! parameters at that σ.

use std::path::{Path, PathBuf};
use std::time::Instant;

use closed_loop::run_summary::RunSummary;
use nalgebra::Vector2;
use plotters::prelude::*;
use rodr_controller::{ControllerKind, ControllerParams, Sample};

use crate::error::{BagError, Result};
use crate::figures::{Decimator, RunFigures};
use crate::plot::{draw_legend, plot_err, union, PALETTE};
use crate::reader::Bag;
use crate::report::{self, ReportOptions};

/// The time series the figures draw.
#[derive(Debug, Clone, Default)]
pub struct RunSeries {
    /// |P_d − P| over time.
    pub error: Decimator,
    /// The smallest positive |P_d − P| (the log scale's floor).
    pub error_min_positive: Option<f64>,
    /// One series per motor voltage.
    pub voltages: Vec<Decimator>,
}

impl RunSeries {
    fn with_motors(n: usize) -> Self {
        RunSeries {
            voltages: vec![Decimator::new(); n],
            ..RunSeries::default()
        }
    }

    fn push(&mut self, t_s: f64, error_norm_m: f64, voltage_v: &[f64]) {
        self.error.push(t_s, error_norm_m);
        if error_norm_m > 0.0 && error_norm_m.is_finite() {
            let m = self.error_min_positive.get_or_insert(error_norm_m);
            *m = m.min(error_norm_m);
        }
        for (d, v) in self.voltages.iter_mut().zip(voltage_v) {
            d.push(t_s, *v);
        }
    }

    fn from_figures(f: RunFigures) -> Self {
        RunSeries {
            error: f.error,
            error_min_positive: f.error_min_positive,
            voltages: f.voltages,
        }
    }
}

/// One compared run.
#[derive(Debug, Clone)]
pub struct ComparedRun {
    /// What the table and legends call it.
    pub label: String,
    /// The run summary of DESIGN.md.
    pub summary: RunSummary,
    /// The law's step cost on this machine, ns (see the module doc).
    pub step_cost_ns: f64,
    /// The series, if the source has them.
    pub series: Option<RunSeries>,
}

/// Samples per pass of the step-cost measurement.
const COST_SAMPLES: usize = 20_000;

/// The mean cost of one step of the law `params` names, ns: best of three passes over
/// [`COST_SAMPLES`] samples along the law's desired trajectory, offset by a few mrad.
pub fn step_cost_ns(params: &ControllerParams) -> Result<f64> {
    let law_error = |e: rodr_controller::ControllerError| BagError::Params {
        record: "controller".into(),
        reason: e.to_string(),
    };
    let mut guide = rodr_controller::build(params.clone()).map_err(law_error)?;
    let samples: Vec<Sample> = (0..COST_SAMPLES)
        .map(|k| {
            let t_s = rodr_controller::sampling::sample_time_s(k as i64, params.sigma_s);
            let d = guide.desired_at(t_s);
            let offset = 0.005 * (t_s * 3.0).sin();
            Sample {
                t_s,
                q_rad: d.q_rad + Vector2::new(offset, -offset),
                qdot_radps: d.qdot_radps,
            }
        })
        .collect();
    let mut best = f64::INFINITY;
    for _ in 0..3 {
        let mut law = rodr_controller::build(params.clone()).map_err(law_error)?;
        let start = Instant::now();
        for s in &samples {
            std::hint::black_box(law.step(std::hint::black_box(s)).map_err(law_error)?);
        }
        best = best.min(start.elapsed().as_secs_f64() * 1e9 / COST_SAMPLES as f64);
    }
    Ok(best)
}

/// A bag's run: its report (which must not have lost data) and its series.
pub fn from_bag(bag: &Bag, label: String, opts: &ReportOptions) -> Result<ComparedRun> {
    let r = report::report(bag, opts, &mut |_, _| {})?;
    if !r.data_loss.is_empty() {
        return Err(BagError::MissingData(format!(
            "{label}: the recording lost data ({}): its figures would not be the run's",
            r.data_loss.join("; ")
        )));
    }
    let mut warnings = Vec::new();
    let params = report::run_params(bag, &opts.controller_node, &opts.plant_node, &mut warnings)?;
    let figures = RunFigures::read(bag, &opts.topics, Some(params.plant.params.link.length_m))?;
    Ok(ComparedRun {
        label,
        summary: r.summary,
        step_cost_ns: step_cost_ns(&params.controller)?,
        series: Some(RunSeries::from_figures(figures)),
    })
}

/// The runs of a summary file: one [`RunSummary`] per non-empty line.
pub fn from_summary_file(path: &Path) -> Result<Vec<ComparedRun>> {
    let text = std::fs::read_to_string(path).map_err(|e| BagError::io(path, e))?;
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let lines: Vec<(usize, &str)> = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
        .collect();
    if lines.is_empty() {
        return Err(BagError::Usage(format!(
            "{}: no run summary in the file",
            path.display()
        )));
    }
    let many = lines.len() > 1;
    lines
        .into_iter()
        .map(|(i, line)| {
            let summary: RunSummary = serde_json::from_str(line).map_err(|e| {
                BagError::Usage(format!(
                    "{}:{}: not a run summary (one JSON object per line, as `--json` prints): {e}",
                    path.display(),
                    i + 1
                ))
            })?;
            let label = if many {
                format!("{stem}:{}", i + 1)
            } else {
                stem.clone()
            };
            summary_run(label, summary)
        })
        .collect()
}

fn summary_run(label: String, summary: RunSummary) -> Result<ComparedRun> {
    let kind = ControllerKind::parse(&summary.controller).map_err(|e| {
        BagError::Usage(format!("{label}: controller `{}`: {e}", summary.controller))
    })?;
    let params = ControllerParams {
        controller: kind,
        sigma_s: summary.sigma_s,
        ..ControllerParams::default()
    };
    Ok(ComparedRun {
        label,
        step_cost_ns: step_cost_ns(&params)?,
        summary,
        series: None,
    })
}

/// The offline runner's run of `scenario` (optionally with another law and duration).
/// An offline run of `rodr-bag compare --offline SCENARIO[:LAW[:OPTION,...]]`: the options are
/// `lag` (every law told the armature's lag, [`closed_loop::LagModel::Armature`]) and `qpos=K`
/// (RODR's Q position entries × K, [`closed_loop::Scenario::with_q_position_scale`]).
#[derive(Debug, Clone, PartialEq)]
pub struct OfflineSpec {
    pub scenario: String,
    pub law: Option<ControllerKind>,
    pub lag: closed_loop::LagModel,
    pub q_position_scale: Option<f64>,
}

impl OfflineSpec {
    /// From `SCENARIO[:LAW[:OPTION,...]]`; the error quotes the spec.
    pub fn parse(spec: &str) -> Result<Self> {
        let bad = |why: String| BagError::Usage(format!("--offline {spec}: {why}"));
        let mut parts = spec.splitn(3, ':');
        let scenario = parts.next().unwrap_or_default().to_string();
        let law = match parts.next() {
            Some(l) => Some(ControllerKind::parse(l).map_err(|e| bad(e.to_string()))?),
            None => None,
        };
        let mut out = OfflineSpec {
            scenario,
            law,
            lag: closed_loop::LagModel::None,
            q_position_scale: None,
        };
        for opt in parts
            .next()
            .unwrap_or_default()
            .split(',')
            .filter(|o| !o.is_empty())
        {
            match opt.split_once('=') {
                None if opt == "lag" => out.lag = closed_loop::LagModel::Armature,
                Some(("qpos", k)) => match k.parse::<f64>() {
                    Ok(k) if k.is_finite() && k > 0.0 => out.q_position_scale = Some(k),
                    _ => return Err(bad(format!("qpos={k}: a number > 0"))),
                },
                _ => return Err(bad(format!("`{opt}`: the options are lag and qpos=K"))),
            }
        }
        Ok(out)
    }

    /// The label of the run: `paper-sim1 (rodr, lag, qpos=1024)`.
    fn label(&self, law: ControllerKind) -> String {
        let mut parts = vec![law.name().to_string()];
        if self.lag == closed_loop::LagModel::Armature {
            parts.push("lag".into());
        }
        if let Some(k) = self.q_position_scale {
            parts.push(format!("qpos={k}"));
        }
        format!("{} ({})", self.scenario, parts.join(", "))
    }
}

/// Runs `spec` offline (its scenario's 40 s, or `duration_s`), with the series.
pub fn from_offline(spec: &OfflineSpec, duration_s: Option<f64>) -> Result<ComparedRun> {
    use closed_loop::offline;
    let usage =
        |e: closed_loop::ClosedLoopError| BagError::Usage(format!("{}: {e}", spec.scenario));
    let mut s = offline::scenario(&spec.scenario).map_err(usage)?;
    if let Some(kind) = spec.law {
        s.controller.controller = kind;
    }
    if let Some(d) = duration_s {
        s = s.with_duration(d);
    }
    s = s.with_lag_model(spec.lag, 0.0);
    if let Some(k) = spec.q_position_scale {
        s = s.with_q_position_scale(k);
    }
    let mut series = RunSeries::with_motors(2);
    let summary = offline::run(&s, |r| {
        series.push(r.t_s, r.error_m.norm(), r.voltage_v.as_slice());
    })
    .map_err(usage)?;
    Ok(ComparedRun {
        label: spec.label(s.controller.controller),
        step_cost_ns: step_cost_ns(&s.controller)?,
        summary,
        series: Some(series),
    })
}

/// Whether `path` is a summary file rather than a bag: a `.json` or `.jsonl` file, or a file
/// whose first non-blank byte is `{`.
pub fn is_summary_file(path: &Path) -> bool {
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("");
    if ext == "json" || ext == "jsonl" {
        return true;
    }
    path.is_file()
        && std::fs::read(path)
            .ok()
            .and_then(|b| b.iter().copied().find(|c| !c.is_ascii_whitespace()))
            == Some(b'{')
}

fn sci(x: f64) -> String {
    format!("{x:.3e}")
}

/// The table's rows: (figure, one cell per run).
pub fn table_rows(runs: &[ComparedRun]) -> Vec<(&'static str, Vec<String>)> {
    type Cell = fn(&ComparedRun) -> String;
    let rows: [(&str, Cell); 12] = [
        ("controller", |r| r.summary.controller.clone()),
        ("status (studies' chatter rule)", |r| {
            closed_loop::run_summary::ChatterRule::default()
                .classify(&r.summary)
                .0
                .name()
                .to_string()
        }),
        ("settle time (|e| < 1 mm) [s]", |r| {
            r.summary
                .settle_time_s
                .map_or("not settled".into(), |t| format!("{t:.3}"))
        }),
        ("final |e| [m]", |r| sci(r.summary.final_error_norm_m)),
        ("max |e|, last period [m]", |r| {
            sci(r.summary.max_error_norm_last_period_m)
        }),
        ("max |e_x| after 10 s [m]", |r| {
            sci(r.summary.max_abs_error_x_after_10s_m)
        }),
        ("max |e_y| after 10 s [m]", |r| {
            sci(r.summary.max_abs_error_y_after_10s_m)
        }),
        ("max |V| motor 1, 2 [V]", |r| {
            let v = r.summary.max_abs_voltage_v;
            format!("{:.2}, {:.2}", v[0], v[1])
        }),
        ("saturated samples (after 1 s)", |r| {
            format!(
                "{} ({})",
                r.summary.saturated_samples, r.summary.saturated_samples_after_1s
            )
        }),
        ("RMS voltage step, t > 1 s [V]", |r| {
            let v = r.summary.rms_voltage_step_v;
            format!("{:.4}, {:.4}", v[0], v[1])
        }),
        ("controller step [ns]", |r| format!("{:.0}", r.step_cost_ns)),
        ("samples, σ [s]", |r| {
            format!("{}, {}", r.summary.samples, r.summary.sigma_s)
        }),
    ];
    rows.into_iter()
        .map(|(name, cell)| (name, runs.iter().map(cell).collect()))
        .collect()
}

/// The side-by-side table as aligned text (a column per run).
pub fn table_text(runs: &[ComparedRun]) -> String {
    let rows = table_rows(runs);
    let first = rows
        .iter()
        .map(|(n, _)| n.chars().count())
        .max()
        .unwrap_or(0);
    let widths: Vec<usize> = (0..runs.len())
        .map(|i| {
            rows.iter()
                .map(|(_, c)| c[i].chars().count())
                .chain([runs[i].label.chars().count()])
                .max()
                .unwrap_or(0)
        })
        .collect();
    let line = |name: &str, cells: &[String]| {
        let mut s = format!("{name:<first$}");
        for (c, w) in cells.iter().zip(&widths) {
            s.push_str(&format!("  {c:>w$}"));
        }
        s.trim_end().to_string() + "\n"
    };
    let labels: Vec<String> = runs.iter().map(|r| r.label.clone()).collect();
    let mut out = line("", &labels);
    for (name, cells) in &rows {
        out.push_str(&line(name, cells));
    }
    out
}

/// One JSON object per run: the label, the step cost and the summary's fields.
pub fn json_lines(runs: &[ComparedRun]) -> Result<String> {
    let mut out = String::new();
    for r in runs {
        let mut v = serde_json::to_value(&r.summary)
            .map_err(|e| BagError::MissingData(format!("JSON: {e}")))?;
        if let Some(o) = v.as_object_mut() {
            o.insert("label".into(), r.label.clone().into());
            o.insert("step_cost_ns".into(), r.step_cost_ns.into());
        }
        out.push_str(&v.to_string());
        out.push('\n');
    }
    Ok(out)
}

/// File names of the comparison's figures.
pub const FIG7: &str = "fig7_error_norms.png";
/// See [`FIG7`].
pub const FIG8: &str = "fig8_voltages.png";

fn with_series(runs: &[ComparedRun]) -> Vec<(&str, &RunSeries)> {
    runs.iter()
        .filter_map(|r| r.series.as_ref().map(|s| (r.label.as_str(), s)))
        .collect()
}

/// Fig. 7: every run's |P_d − P| on one log plot.
pub fn plot_error_norms(runs: &[ComparedRun], path: &Path) -> Result<()> {
    let runs = with_series(runs);
    if runs.iter().all(|(_, s)| s.error.t_range().is_none()) {
        return Err(BagError::MissingData("no run has an error series".into()));
    }
    let floor = runs
        .iter()
        .filter_map(|(_, s)| s.error_min_positive)
        .reduce(f64::min);
    let lines: Vec<(&str, &Decimator)> = runs.iter().map(|(l, s)| (*l, &s.error)).collect();
    crate::plot::plot_error_lines(path, "End-point error norms (fig. 7)", &lines, floor)
}

/// Fig. 8: every run's motor voltages, one panel per motor.
pub fn plot_voltages(runs: &[ComparedRun], path: &Path) -> Result<()> {
    crate::plot::load_font()?;
    let runs = with_series(runs);
    let motors = runs
        .iter()
        .map(|(_, s)| s.voltages.len())
        .max()
        .unwrap_or(0);
    let all = || runs.iter().flat_map(|(_, s)| s.voltages.iter());
    let (Some((t0, t1)), Some((lo, hi))) = (
        union(all().map(Decimator::t_range)),
        union(all().map(Decimator::y_range)),
    ) else {
        return Err(BagError::MissingData("no run has a voltage series".into()));
    };
    let pad = ((hi - lo) * 0.08).max(1.0);
    let e = plot_err(path);
    let root = BitMapBackend::new(path, (1100, 380 * motors as u32)).into_drawing_area();
    root.fill(&WHITE).map_err(&e)?;
    for (m, area) in root.split_evenly((motors, 1)).iter().enumerate() {
        let mut chart = ChartBuilder::on(area)
            .caption(
                format!("Motor {} voltage (fig. 8; fig. 4 overlaid)", m + 1),
                ("sans-serif", 22),
            )
            .margin(12)
            .x_label_area_size(45)
            .y_label_area_size(70)
            .build_cartesian_2d(t0..t1.max(t0 + 1e-3), (lo - pad)..(hi + pad))
            .map_err(&e)?;
        chart
            .configure_mesh()
            .x_desc("t [s]")
            .y_desc(format!("v{} [V]", m + 1))
            .label_style(("sans-serif", 16))
            .axis_desc_style(("sans-serif", 18))
            .draw()
            .map_err(&e)?;
        for (i, (label, s)) in runs.iter().enumerate() {
            let Some(d) = s.voltages.get(m) else { continue };
            let c = PALETTE[i % PALETTE.len()];
            chart
                .draw_series(LineSeries::new(d.points(), c.stroke_width(1)))
                .map_err(&e)?
                .label(*label)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 24, y)], c.stroke_width(2))
                });
        }
        draw_legend(&mut chart).map_err(&e)?;
    }
    root.present().map_err(&e)?;
    Ok(())
}

/// Writes figs. 7 and 8 into `dir` (created if missing); returns the files written.
pub fn plot_comparison(runs: &[ComparedRun], dir: &Path) -> Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir).map_err(|e| BagError::io(dir, e))?;
    let fig7 = dir.join(FIG7);
    plot_error_norms(runs, &fig7)?;
    let fig8 = dir.join(FIG8);
    plot_voltages(runs, &fig8)?;
    Ok(vec![fig7, fig8])
}
