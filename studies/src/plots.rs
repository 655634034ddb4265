//! PNG figures of a study (plotters' bitmap backend, text by its pure-Rust `ab_glyph` path from
//! a TrueType font read at run time, as `bags::plot` does: `$RODR_PLOT_FONT`, else DejaVu Sans):
//! - `error_vs_<axis>.png` for each swept numeric axis (not the seed): the last period's max
//!   error norm against the axis, log y, per controller the median (solid) and the max (thin)
//!   over the other axes; a cross at the bottom marks values where some run was not ok, a ring
//!   on the median a value where some run chattered (a scatter draws chattering runs as crosses).
//!   Monte-Carlo ranges: a scatter of every run.
//! - `map_<law>_<x>_<y>.png` when two numeric axes are listed: a heat map of the median
//!   (log colour scale shared by all laws), each cell labelled, failures counted.

use crate::run::{Job, Outcome, Status};
use crate::study_file::{AxisKey, AxisSpec, AxisValue, Mode, Study};
use crate::table::{controllers, error_of, median, num};
use plotters::coord::combinators::{IntoLogRange, LogCoord};
use plotters::coord::ranged1d::SegmentValue;
use plotters::prelude::*;
use plotters::style::FontStyle;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

const FONT_CANDIDATES: &[&str] = &[
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/truetype/liberation/LiberationSans-Regular.ttf",
    "/usr/share/fonts/truetype/freefont/FreeSans.ttf",
];

static FONT: OnceLock<Result<PathBuf, String>> = OnceLock::new();

fn register(path: &Path) -> Result<(), String> {
    let bytes = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
    // plotters keeps registered fonts for the life of the process.
    let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
    plotters::style::register_font("sans-serif", FontStyle::Normal, bytes)
        .map_err(|_| format!("{}: not a usable TrueType font", path.display()))
}

/// Loads the figure font once per process.
pub fn load_font() -> Result<PathBuf, String> {
    FONT.get_or_init(|| {
        if let Some(p) = std::env::var_os("RODR_PLOT_FONT") {
            let p = PathBuf::from(p);
            return register(&p)
                .map(|()| p)
                .map_err(|e| format!("RODR_PLOT_FONT={e}"));
        }
        FONT_CANDIDATES
            .iter()
            .map(Path::new)
            .find(|p| p.is_file() && register(p).is_ok())
            .map(Path::to_owned)
            .ok_or_else(|| {
                format!(
                    "no font: install fonts-dejavu-core or set RODR_PLOT_FONT ({} missing)",
                    FONT_CANDIDATES[0]
                )
            })
    })
    .clone()
}

const COLOURS: [RGBColor; 6] = [
    RGBColor(0, 90, 181),
    RGBColor(220, 50, 32),
    RGBColor(0, 150, 60),
    RGBColor(150, 60, 170),
    RGBColor(230, 140, 0),
    RGBColor(80, 80, 80),
];

fn err<E: std::fmt::Display>(path: &Path) -> impl Fn(E) -> String + '_ {
    move |e| format!("{}: {e}", path.display())
}

/// Every figure of the study into `dir`; returns the files written.
pub fn plot_all(
    dir: &Path,
    study: &Study,
    jobs: &[Job],
    outcomes: &[Outcome],
) -> Result<Vec<PathBuf>, String> {
    load_font()?;
    let mut written = Vec::new();
    for (key, spec) in &study.axes {
        if !key.is_numeric() || *key == AxisKey::Seed {
            continue;
        }
        let swept = match spec {
            AxisSpec::List(v) => v.len() > 1,
            _ => true,
        };
        if swept {
            let p = dir.join(format!("error_vs_{}.png", key.name()));
            error_vs_axis(&p, *key, spec, jobs, outcomes)?;
            written.push(p);
        }
    }
    if let Some((kx, vx, ky, vy)) = map_axes(study) {
        written.extend(heat_maps(dir, (kx, &vx), (ky, &vy), jobs, outcomes)?);
    }
    Ok(written)
}

fn map_axes(study: &Study) -> Option<(AxisKey, Vec<AxisValue>, AxisKey, Vec<AxisValue>)> {
    if study.mode != Mode::Grid {
        return None;
    }
    let mut lists = study.axes.iter().filter_map(|(k, s)| match s {
        AxisSpec::List(v) if v.len() > 1 && k.is_numeric() && *k != AxisKey::Seed => {
            Some((*k, v.clone()))
        }
        _ => None,
    });
    let (kx, vx) = lists.next()?;
    let (ky, vy) = lists.next()?;
    Some((kx, vx, ky, vy))
}

fn log_range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|x| x.is_finite() && *x > 0.0)
        .fold((f64::MAX, f64::MIN), |(a, b), x| (a.min(x), b.max(x)));
    if lo > hi {
        return (1e-6, 1.0);
    }
    let lo = 10f64.powf(lo.log10().floor());
    let hi = 10f64.powf(hi.log10().ceil()).max(lo * 10.0);
    // At most MAX_LOG_SPAN (see `x_range`): errors further below the largest are off the chart.
    (lo.max(hi / MAX_LOG_SPAN), hi)
}

/// The widest range, hi/lo, drawn on a log axis: 30 decades.
const MAX_LOG_SPAN: f64 = 1e30;

/// Per controller: (x, median, max, any not ok, any chattering) for each listed value.
type Series = Vec<(String, Vec<(f64, f64, f64, bool, bool)>)>;

fn series(key: AxisKey, values: &[AxisValue], jobs: &[Job], outcomes: &[Outcome]) -> Series {
    controllers(jobs)
        .into_iter()
        .map(|c| {
            let pts = values
                .iter()
                .filter_map(|v| {
                    let rows: Vec<&Outcome> = jobs
                        .iter()
                        .zip(outcomes)
                        .filter(|(j, _)| j.group == c && j.point.get(key) == Some(v))
                        .map(|(_, o)| o)
                        .collect();
                    let e: Vec<f64> = rows.iter().map(|o| error_of(o)).collect();
                    let bad = rows.iter().any(|o| o.status != Status::Ok);
                    let chat = rows.iter().any(|o| o.status == Status::Chattering);
                    let max = e
                        .iter()
                        .copied()
                        .filter(|x| x.is_finite())
                        .fold(f64::NAN, f64::max);
                    Some((v.as_f64()?, median(e), max, bad, chat))
                })
                .collect();
            (c, pts)
        })
        .collect()
}

/// The x range, padded; log when the values are positive and span a factor 20 or more.
fn x_range(xs: &[f64]) -> (bool, f64, f64) {
    let (lo, hi) = xs
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), x| (a.min(*x), b.max(*x)));
    // A log axis for a range over 20×, up to MAX_LOG_SPAN: plotters 0.3's LogCoord key points
    // run for minutes over hundreds of decades (a 1e300 V disturbance axis), so a wider range
    // is drawn linear: every point still shows, squeezed.
    if lo > 0.0 && hi / lo >= 20.0 && hi / lo <= MAX_LOG_SPAN {
        let f = (hi / lo).powf(0.04);
        return (true, lo / f, hi * f);
    }
    let pad = ((hi - lo) * 0.04).max(1e-9);
    (false, lo - pad, hi + pad)
}

/// Every run's (group, x, error, chattering) for a drawn axis; per group (x, median, max, any
/// not ok, any chattering) for a listed one.
type Scatter = Vec<(String, f64, f64, bool)>;

fn points_of(
    key: AxisKey,
    spec: &AxisSpec,
    jobs: &[Job],
    outcomes: &[Outcome],
) -> (Scatter, Series) {
    match spec {
        AxisSpec::List(values) => (Vec::new(), series(key, values, jobs, outcomes)),
        _ => (
            jobs.iter()
                .zip(outcomes)
                .filter_map(|(j, o)| {
                    let x = j.point.get(key)?.as_f64()?;
                    let chat = o.status == Status::Chattering;
                    Some((j.group.clone(), x, error_of(o), chat))
                })
                .collect(),
            Vec::new(),
        ),
    }
}

type ErrChart<'a, 'b, X> = ChartContext<'a, BitMapBackend<'b>, Cartesian2d<X, LogCoord<f64>>>;

fn positive(y: f64) -> bool {
    y.is_finite() && y > 0.0
}

fn draw_scatter<X: Ranged<ValueType = f64>>(
    chart: &mut ErrChart<X>,
    scatter: &Scatter,
    groups: &[String],
) -> Result<(), String> {
    for (i, c) in groups.iter().enumerate() {
        let col = COLOURS[i % COLOURS.len()];
        let pts = |chat: bool| -> Vec<(f64, f64)> {
            scatter
                .iter()
                .filter(|r| &r.0 == c && positive(r.2) && r.3 == chat)
                .map(|r| (r.1, r.2))
                .collect()
        };
        let (calm, chattering) = (pts(false), pts(true));
        chart
            .draw_series(calm.iter().map(|p| Circle::new(*p, 3, col.filled())))
            .map_err(|e| e.to_string())?
            .label(format!("{c} (cross: chattering)"))
            .legend(move |(x, y)| Circle::new((x + 10, y), 4, col.filled()));
        chart
            .draw_series(
                chattering
                    .iter()
                    .map(|p| Cross::new(*p, 4, col.stroke_width(2))),
            )
            .map_err(|e| e.to_string())?;
    }
    Ok(())
}

fn draw_lines<X: Ranged<ValueType = f64>>(
    chart: &mut ErrChart<X>,
    listed: &Series,
    bottom: f64,
) -> Result<(), String> {
    let e = |e: plotters::drawing::DrawingAreaErrorKind<_>| e.to_string();
    for (i, (c, pts)) in listed.iter().enumerate() {
        let col = COLOURS[i % COLOURS.len()];
        let pick = |f: fn(&(f64, f64, f64, bool, bool)) -> f64| -> Vec<(f64, f64)> {
            pts.iter()
                .filter(|p| positive(f(p)))
                .map(|p| (p.0, f(p)))
                .collect()
        };
        let (med, mx) = (pick(|p| p.1), pick(|p| p.2));
        chart
            .draw_series(LineSeries::new(med.clone(), col.stroke_width(3)))
            .map_err(e)?
            .label(format!("{c}: median (thin: max)"))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], col.stroke_width(3)));
        chart
            .draw_series(med.iter().map(|p| Circle::new(*p, 4, col.filled())))
            .map_err(e)?;
        chart
            .draw_series(LineSeries::new(mx, col.stroke_width(1)))
            .map_err(e)?;
        chart
            .draw_series(
                pts.iter()
                    .filter(|p| p.3)
                    .map(|p| Cross::new((p.0, bottom), 7, col.stroke_width(2))),
            )
            .map_err(e)?;
        chart
            .draw_series(
                pts.iter()
                    .filter(|p| p.4 && positive(p.1))
                    .map(|p| Circle::new((p.0, p.1), 10, col.stroke_width(2))),
            )
            .map_err(e)?;
    }
    Ok(())
}

/// What one error-vs-axis figure shows.
struct ErrFigure<'a> {
    key: AxisKey,
    scatter: Scatter,
    listed: Series,
    groups: Vec<String>,
    y: (f64, f64),
    path: &'a Path,
}

fn error_vs_axis(
    path: &Path,
    key: AxisKey,
    spec: &AxisSpec,
    jobs: &[Job],
    outcomes: &[Outcome],
) -> Result<(), String> {
    let (scatter, listed) = points_of(key, spec, jobs, outcomes);
    let xs: Vec<f64> = scatter
        .iter()
        .map(|r| r.1)
        .chain(listed.iter().flat_map(|(_, p)| p.iter().map(|q| q.0)))
        .collect();
    let ys = scatter.iter().map(|r| r.2).chain(
        listed
            .iter()
            .flat_map(|(_, p)| p.iter().flat_map(|q| [q.1, q.2])),
    );
    let (ylo, yhi) = log_range(ys);
    let (logx, xlo, xhi) = x_range(&xs);
    let fig = ErrFigure {
        key,
        scatter,
        listed,
        groups: controllers(jobs),
        // A decade of headroom above for the legend, half a decade below for the marks.
        y: (ylo / 3.0, yhi * 10.0),
        path,
    };
    if logx {
        draw_error_figure(&fig, (xlo..xhi).log_scale(), true)
    } else {
        draw_error_figure(&fig, xlo..xhi, false)
    }
}

fn draw_error_figure<X>(fig: &ErrFigure, x: X, logx: bool) -> Result<(), String>
where
    X: plotters::coord::ranged1d::AsRangedCoord<Value = f64>,
    X::CoordDescType: Ranged<ValueType = f64> + plotters::coord::ranged1d::ValueFormatter<f64>,
{
    let (path, key) = (fig.path, fig.key);
    let e = err(path);
    let root = BitMapBackend::new(path, (1000, 600)).into_drawing_area();
    root.fill(&WHITE).map_err(&e)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            format!("Max end-point error over the last period vs {}", key.name()),
            ("sans-serif", 24),
        )
        .margin(16)
        .x_label_area_size(50)
        .y_label_area_size(90)
        .build_cartesian_2d(x, (fig.y.0..fig.y.1).log_scale())
        .map_err(&e)?;
    let marks = if fig.listed.is_empty() {
        ""
    } else {
        "   (x at the bottom: some runs not ok; ring: some chattering)"
    };
    let scale = if logx { ", log scale" } else { "" };
    let xdesc = format!("{}{scale}{marks}", key.name());
    chart
        .configure_mesh()
        .x_desc(xdesc)
        .y_desc("max |P_d - P|, last period [m]")
        .x_label_formatter(&|v| num(*v))
        .y_label_formatter(&|v| format!("{v:.0e}"))
        .label_style(("sans-serif", 15))
        .axis_desc_style(("sans-serif", 18))
        .draw()
        .map_err(&e)?;
    let named = |m: String| format!("{}: {m}", path.display());
    draw_scatter(&mut chart, &fig.scatter, &fig.groups).map_err(named)?;
    draw_lines(&mut chart, &fig.listed, fig.y.0 * 1.6).map_err(named)?;
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 15))
        .position(SeriesLabelPosition::UpperLeft)
        .draw()
        .map_err(&e)?;
    root.present().map_err(&e)?;
    Ok(())
}

/// A group name as part of a file name: `rodr compensate_delay=true` → `rodr_compensate_delay-true`.
fn file_safe(s: &str) -> String {
    s.chars()
        .map(|c| match c {
            '=' => '-',
            c if c.is_ascii_alphanumeric() || c == '-' || c == '.' => c,
            _ => '_',
        })
        .collect()
}

fn label_of(v: &AxisValue) -> String {
    v.as_f64().map_or_else(|| v.to_string(), num)
}

/// A colour for t in [0, 1] (dark blue → green → yellow, viridis-like).
fn colour(t: f64) -> RGBColor {
    const A: [(f64, f64, f64); 5] = [
        (68.0, 1.0, 84.0),
        (59.0, 82.0, 139.0),
        (33.0, 145.0, 140.0),
        (94.0, 201.0, 98.0),
        (253.0, 231.0, 37.0),
    ];
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let s = t * 4.0;
    let i = (s.floor() as usize).min(3);
    let f = s - i as f64;
    let mix = |a: f64, b: f64| (a + (b - a) * f).round() as u8;
    RGBColor(
        mix(A[i].0, A[i + 1].0),
        mix(A[i].1, A[i + 1].1),
        mix(A[i].2, A[i + 1].2),
    )
}

/// Per cell (ix, iy): median error and number of runs not ok.
type Cells = Vec<(usize, usize, f64, usize)>;

fn cells(
    c: &str,
    (kx, vx): (AxisKey, &[AxisValue]),
    (ky, vy): (AxisKey, &[AxisValue]),
    jobs: &[Job],
    outcomes: &[Outcome],
) -> Cells {
    let mut out = Vec::new();
    for (ix, x) in vx.iter().enumerate() {
        for (iy, y) in vy.iter().enumerate() {
            let rows: Vec<&Outcome> = jobs
                .iter()
                .zip(outcomes)
                .filter(|(j, _)| {
                    j.group == c && j.point.get(kx) == Some(x) && j.point.get(ky) == Some(y)
                })
                .map(|(_, o)| o)
                .collect();
            let bad = rows.iter().filter(|o| o.status != Status::Ok).count();
            out.push((
                ix,
                iy,
                median(rows.iter().map(|o| error_of(o)).collect()),
                bad,
            ));
        }
    }
    out
}

fn heat_maps(
    dir: &Path,
    x: (AxisKey, &[AxisValue]),
    y: (AxisKey, &[AxisValue]),
    jobs: &[Job],
    outcomes: &[Outcome],
) -> Result<Vec<PathBuf>, String> {
    let all: Vec<(String, Cells)> = controllers(jobs)
        .into_iter()
        .map(|c| {
            let cs = cells(&c, x, y, jobs, outcomes);
            (c, cs)
        })
        .collect();
    let (lo, hi) = log_range(all.iter().flat_map(|(_, cs)| cs.iter().map(|c| c.2)));
    let mut written = Vec::new();
    for (c, cs) in &all {
        let p = dir.join(format!(
            "map_{}_{}_{}.png",
            file_safe(c),
            x.0.name(),
            y.0.name()
        ));
        heat_map(&p, c, x, y, cs, (lo.log10(), hi.log10()))?;
        written.push(p);
    }
    Ok(written)
}

fn heat_map(
    path: &Path,
    c: &str,
    (kx, vx): (AxisKey, &[AxisValue]),
    (ky, vy): (AxisKey, &[AxisValue]),
    cs: &Cells,
    (l0, l1): (f64, f64),
) -> Result<(), String> {
    let e = err(path);
    let root = BitMapBackend::new(path, (1000, 700)).into_drawing_area();
    root.fill(&WHITE).map_err(&e)?;
    let (left, right) = root.split_horizontally(880);
    let mut chart = ChartBuilder::on(&left)
        .caption(
            format!(
                "{c}: median max error, last period [m], {} x {}",
                kx.name(),
                ky.name()
            ),
            ("sans-serif", 22),
        )
        .margin(16)
        .x_label_area_size(50)
        .y_label_area_size(80)
        // A segmented 0..n-1 has the n segments CenterOf(0..n).
        .build_cartesian_2d(
            (0..vx.len() - 1).into_segmented(),
            (0..vy.len() - 1).into_segmented(),
        )
        .map_err(&e)?;
    let label = |vals: &[AxisValue], s: &SegmentValue<usize>| match s {
        SegmentValue::CenterOf(i) => vals.get(*i).map(label_of).unwrap_or_default(),
        _ => String::new(),
    };
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc(kx.name())
        .y_desc(ky.name())
        .x_labels(vx.len())
        .y_labels(vy.len())
        .x_label_formatter(&|s| label(vx, s))
        .y_label_formatter(&|s| label(vy, s))
        .label_style(("sans-serif", 15))
        .axis_desc_style(("sans-serif", 18))
        .draw()
        .map_err(&e)?;
    let t = |v: f64| (v.log10() - l0) / (l1 - l0);
    chart
        .draw_series(cs.iter().map(|&(ix, iy, v, _)| {
            let fill = if v.is_finite() && v > 0.0 {
                colour(t(v))
            } else {
                RGBColor(60, 60, 60)
            };
            Rectangle::new(
                [
                    (SegmentValue::Exact(ix), SegmentValue::Exact(iy)),
                    (SegmentValue::Exact(ix + 1), SegmentValue::Exact(iy + 1)),
                ],
                fill.filled(),
            )
        }))
        .map_err(&e)?;
    chart
        .draw_series(cs.iter().map(|&(ix, iy, v, bad)| {
            let text = match (v.is_finite(), bad) {
                (true, 0) => format!("{v:.1e}"),
                (true, n) => format!("{v:.1e} ({n}!)"),
                (false, n) => format!("{n} failed"),
            };
            let dark = !(v.is_finite() && t(v) > 0.6);
            let style = ("sans-serif", 13)
                .into_font()
                .color(if dark { &WHITE } else { &BLACK });
            Text::new(
                text,
                (SegmentValue::CenterOf(ix), SegmentValue::CenterOf(iy)),
                style,
            )
        }))
        .map_err(&e)?;
    colour_bar(&right, (l0, l1)).map_err(|m| format!("{}: {m}", path.display()))?;
    root.present().map_err(&e)?;
    Ok(())
}

fn colour_bar(
    area: &DrawingArea<BitMapBackend, plotters::coord::Shift>,
    (l0, l1): (f64, f64),
) -> Result<(), String> {
    let mut bar = ChartBuilder::on(area)
        .margin_top(60)
        .margin_bottom(66)
        .margin_right(10)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..1.0, l0..l1)
        .map_err(|e| e.to_string())?;
    bar.configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_label_formatter(&|v| format!("{:.1e}", 10f64.powf(*v)))
        .label_style(("sans-serif", 13))
        .draw()
        .map_err(|e| e.to_string())?;
    let n = 100;
    bar.draw_series((0..n).map(|i| {
        let a = l0 + (l1 - l0) * i as f64 / n as f64;
        let b = l0 + (l1 - l0) * (i + 1) as f64 / n as f64;
        Rectangle::new(
            [(0.0, a), (1.0, b)],
            colour(i as f64 / (n - 1) as f64).filled(),
        )
    }))
    .map_err(|e| e.to_string())?;
    Ok(())
}
