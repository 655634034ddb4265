//! The paper's figures from a bag, as PNG (plotters, bitmap backend):
//! - fig. 2: end-point path P and desired path P_d in the x-y plane (P from eq. (58));
//! - fig. 3: the end-point error norm |P_d − P| over time, log scale;
//! - fig. 4: the two commanded motor voltages over time.
//!
//! The bag is read once, as a stream, into [`RunFigures`]: the series are thinned to what the
//! figure's pixels can show (min/max decimation per column, a spike anywhere stays visible), so
//! memory does not grow with the run.
//!
//! Text is rendered by plotters' pure-Rust `ab_glyph` path from a TrueType font read at run
//! time: `$RODR_PLOT_FONT`, else DejaVu Sans (Debian package `fonts-dejavu-core`), else a few
//! other common sans fonts. No fontconfig or freetype is needed to build or run.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use plotters::coord::combinators::IntoLogRange;
use plotters::prelude::*;
use plotters::style::FontStyle;

use crate::error::{BagError, Result};
use crate::figures::{Decimator, RunFigures};
use crate::reader::Bag;
use crate::run::RunTopics;

/// Font files tried in order after `$RODR_PLOT_FONT`.
pub const FONT_CANDIDATES: &[&str] = &[
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu-sans-fonts/DejaVuSans.ttf",
    "/usr/share/fonts/truetype/liberation/LiberationSans-Regular.ttf",
    "/usr/share/fonts/liberation/LiberationSans-Regular.ttf",
    "/usr/share/fonts/truetype/freefont/FreeSans.ttf",
    "/System/Library/Fonts/Supplemental/Arial.ttf",
];

static FONT: OnceLock<std::result::Result<PathBuf, String>> = OnceLock::new();

fn register(path: &Path) -> std::result::Result<(), String> {
    let bytes = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
    // plotters keeps registered fonts for the life of the process.
    let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
    plotters::style::register_font("sans-serif", FontStyle::Normal, bytes)
        .map_err(|_| format!("{}: not a usable TrueType/OpenType font", path.display()))
}

/// Loads the figure font once per process; returns the file used.
pub fn load_font() -> Result<PathBuf> {
    FONT.get_or_init(|| {
        if let Some(p) = std::env::var_os("RODR_PLOT_FONT") {
            let p = PathBuf::from(p);
            return register(&p)
                .map(|()| p)
                .map_err(|e| format!("RODR_PLOT_FONT={e}"));
        }
        for c in FONT_CANDIDATES {
            let p = Path::new(c);
            if p.is_file() && register(p).is_ok() {
                return Ok(p.to_owned());
            }
        }
        Err(format!(
            "none of {} exists; install the Debian package fonts-dejavu-core or set \
             RODR_PLOT_FONT to a .ttf file",
            FONT_CANDIDATES[0]
        ))
    })
    .clone()
    .map_err(BagError::NoFont)
}

pub(crate) fn plot_err<E: std::fmt::Display>(path: &Path) -> impl Fn(E) -> BagError + '_ {
    move |e| BagError::Plot {
        path: path.to_owned(),
        reason: e.to_string(),
    }
}

/// Range covering `v` with a margin; a flat series gets ±1 around its value.
fn padded(min: f64, max: f64, frac: f64) -> (f64, f64) {
    if !(min.is_finite() && max.is_finite()) {
        return (-1.0, 1.0);
    }
    let span = max - min;
    if span <= f64::EPSILON * max.abs().max(1.0) {
        return (min - 1.0, max + 1.0);
    }
    (min - frac * span, max + frac * span)
}

const BLUE_P: RGBColor = RGBColor(31, 119, 180);
const RED_D: RGBColor = RGBColor(214, 39, 40);

/// Line colours in order: one per series (motor, run).
pub(crate) const PALETTE: [RGBColor; 6] = [
    BLUE_P,
    RED_D,
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(23, 190, 207),
];

/// The bounding box of both paths: (x0, x1, y0, y1).
fn paths_bbox(f: &RunFigures) -> Option<(f64, f64, f64, f64)> {
    let boxes = [f.actual.bbox(), f.desired.bbox()];
    boxes
        .into_iter()
        .flatten()
        .reduce(|a, b| (a.0.min(b.0), a.1.max(b.1), a.2.min(b.2), a.3.max(b.3)))
}

/// Fig. 2: the end-point path P(q) and the desired path P_d = P(q_d) in the x-y plane.
pub fn plot_path(f: &RunFigures, path: &Path) -> Result<()> {
    load_font()?;
    let (Some(start), Some((x0, x1, y0, y1))) = (f.start, paths_bbox(f)) else {
        return Err(BagError::MissingData(
            "no joint states to draw the path".into(),
        ));
    };
    // Equal scales on both axes: a square window around the data.
    let half = ((x1 - x0).max(y1 - y0) * 0.55).max(1e-3);
    let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
    let e = plot_err(path);
    let root = BitMapBackend::new(path, (820, 800)).into_drawing_area();
    root.fill(&WHITE).map_err(&e)?;
    let mut chart = ChartBuilder::on(&root)
        .caption("End-point path (fig. 2)", ("sans-serif", 26))
        .margin(16)
        .x_label_area_size(50)
        .y_label_area_size(70)
        .build_cartesian_2d(cx - half..cx + half, cy - half..cy + half)
        .map_err(&e)?;
    chart
        .configure_mesh()
        .x_desc("x [m]")
        .y_desc("y [m]")
        .label_style(("sans-serif", 16))
        .axis_desc_style(("sans-serif", 20))
        .draw()
        .map_err(&e)?;
    if !f.desired.is_empty() {
        let runs = f.desired.runs().iter();
        chart
            .draw_series(runs.map(|r| PathElement::new(r.clone(), RED_D.stroke_width(3))))
            .map_err(&e)?
            .label("desired path P_d")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], RED_D.stroke_width(3)));
    }
    let runs = f.actual.runs().iter();
    chart
        .draw_series(runs.map(|r| PathElement::new(r.clone(), BLUE_P.stroke_width(1))))
        .map_err(&e)?
        .label("end point P")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], BLUE_P.stroke_width(2)));
    chart
        .draw_series(std::iter::once(Circle::new(start, 6, BLACK.filled())))
        .map_err(&e)?
        .label("P(0)")
        .legend(|(x, y)| Circle::new((x + 12, y), 5, BLACK.filled()));
    draw_legend(&mut chart).map_err(&e)?;
    root.present().map_err(&e)?;
    Ok(())
}

/// The legend all three figures share: upper right, on a translucent white box.
pub(crate) fn draw_legend<'a, DB: DrawingBackend + 'a, CT: CoordTranslate>(
    chart: &mut ChartContext<'a, DB, CT>,
) -> std::result::Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    chart
        .configure_series_labels()
        .label_font(("sans-serif", 18))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(SeriesLabelPosition::UpperRight)
        .draw()
}

/// Fig. 3: |P_d − P| over time, on a log scale (states paired with references by stamp).
pub fn plot_error(f: &RunFigures, path: &Path) -> Result<()> {
    if f.error.t_range().is_none() {
        return Err(BagError::MissingData(
            "no joint state has a reference of the same stamp: cannot compute |P_d - P|".into(),
        ));
    }
    plot_error_lines(
        path,
        "End-point error norm (fig. 3)",
        &[("|P_d - P|", &f.error)],
        f.error_min_positive,
    )
}

/// The smallest interval holding every given one.
pub(crate) fn union(ranges: impl Iterator<Item = Option<(f64, f64)>>) -> Option<(f64, f64)> {
    ranges.flatten().reduce(|a, b| (a.0.min(b.0), a.1.max(b.1)))
}

/// Error-norm series on one log plot (figs. 3 and 7), one colour of [`PALETTE`] each; `floor` is
/// the smallest positive value of all (`None`: every value is 0). A series without points draws
/// nothing; it is an error only if none has any.
pub(crate) fn plot_error_lines(
    path: &Path,
    caption: &str,
    lines: &[(&str, &Decimator)],
    floor: Option<f64>,
) -> Result<()> {
    load_font()?;
    let range = |r: fn(&Decimator) -> Option<(f64, f64)>| union(lines.iter().map(|(_, d)| r(d)));
    let (Some((t0, t1)), Some((_, max))) = (range(Decimator::t_range), range(Decimator::y_range))
    else {
        return Err(BagError::MissingData("no error series to draw".into()));
    };
    let (lo, hi) = match floor {
        Some(lo) => (lo, max),
        None => (1e-12, 1e-11), // all errors exactly zero
    };
    let lo = 10f64.powf(lo.log10().floor()).max(1e-16);
    let hi = 10f64.powf(hi.log10().ceil()).max(lo * 10.0);
    let t1 = t1.max(t0 + 1e-3);
    let e = plot_err(path);
    let root = BitMapBackend::new(path, (1100, 560)).into_drawing_area();
    root.fill(&WHITE).map_err(&e)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(caption, ("sans-serif", 26))
        .margin(16)
        .x_label_area_size(50)
        .y_label_area_size(90)
        .build_cartesian_2d(t0..t1, (lo..hi).log_scale())
        .map_err(&e)?;
    chart
        .configure_mesh()
        .x_desc("t [s]")
        .y_desc("|P_d - P| [m] (log scale)")
        .y_label_formatter(&|v| format!("{v:.0e}"))
        .label_style(("sans-serif", 16))
        .axis_desc_style(("sans-serif", 20))
        .draw()
        .map_err(&e)?;
    for (i, (label, d)) in lines.iter().enumerate() {
        let c = PALETTE[i % PALETTE.len()];
        chart
            .draw_series(LineSeries::new(
                d.points().into_iter().map(|(t, e)| (t, e.max(lo))),
                c.stroke_width(1),
            ))
            .map_err(&e)?
            .label(*label)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], c.stroke_width(2)));
    }
    draw_legend(&mut chart).map_err(&e)?;
    root.present().map_err(&e)?;
    Ok(())
}

/// Fig. 4: the commanded motor voltages over time.
pub fn plot_voltages(f: &RunFigures, path: &Path) -> Result<()> {
    load_font()?;
    if f.commands == 0 {
        return Err(BagError::MissingData("no motor voltage commands".into()));
    }
    let n = f.voltages.len();
    let span = |r: fn(&crate::figures::Decimator) -> Option<(f64, f64)>| {
        f.voltages
            .iter()
            .filter_map(r)
            .fold((f64::MAX, f64::MIN), |(a, b), (lo, hi)| {
                (a.min(lo), b.max(hi))
            })
    };
    let (lo, hi) = span(crate::figures::Decimator::y_range);
    let (lo, hi) = padded(lo, hi, 0.08);
    let (t0, t1) = match span(crate::figures::Decimator::t_range) {
        (t0, t1) if t0 <= t1 => (t0, t1),
        _ => (0.0, 1.0),
    };
    let t1 = t1.max(t0 + 1e-3);
    let e = plot_err(path);
    let root = BitMapBackend::new(path, (1100, 560)).into_drawing_area();
    root.fill(&WHITE).map_err(&e)?;
    let mut chart = ChartBuilder::on(&root)
        .caption("Motor voltages (fig. 4)", ("sans-serif", 26))
        .margin(16)
        .x_label_area_size(50)
        .y_label_area_size(70)
        .build_cartesian_2d(t0..t1, lo..hi)
        .map_err(&e)?;
    chart
        .configure_mesh()
        .x_desc("t [s]")
        .y_desc("voltage [V]")
        .label_style(("sans-serif", 16))
        .axis_desc_style(("sans-serif", 20))
        .draw()
        .map_err(&e)?;
    for k in 0..n {
        let c = PALETTE[k % 3];
        chart
            .draw_series(LineSeries::new(f.voltages[k].points(), c.stroke_width(1)))
            .map_err(&e)?
            .label(format!("v{} (motor {})", k + 1, k + 1))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], c.stroke_width(2)));
    }
    draw_legend(&mut chart).map_err(&e)?;
    root.present().map_err(&e)?;
    Ok(())
}

/// What [`plot_run`] produced.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct PlotOutput {
    /// Figures written.
    pub written: Vec<PathBuf>,
    /// Figures left out, with the reason.
    pub skipped: Vec<(String, String)>,
}

/// File names of the figures.
pub const FIG2: &str = "fig2_path.png";
/// See [`FIG2`].
pub const FIG3: &str = "fig3_error_norm.png";
/// See [`FIG2`].
pub const FIG4: &str = "fig4_voltages.png";

/// Writes figs. 2-4 into `dir` (created if missing). A figure whose data is missing is skipped
/// and listed; it is an error only if none can be drawn or a drawing fails.
pub fn plot_run(run: &RunFigures, dir: &Path) -> Result<PlotOutput> {
    load_font()?;
    std::fs::create_dir_all(dir).map_err(|e| BagError::io(dir, e))?;
    let mut out = PlotOutput::default();
    type Fig = fn(&RunFigures, &Path) -> Result<()>;
    let figs: [(&str, Fig); 3] = [(FIG2, plot_path), (FIG3, plot_error), (FIG4, plot_voltages)];
    for (name, f) in figs {
        let p = dir.join(name);
        match f(run, &p) {
            Ok(()) => out.written.push(p),
            Err(BagError::MissingData(why)) => out.skipped.push((name.to_owned(), why)),
            Err(e) => return Err(e),
        }
    }
    if out.written.is_empty() {
        let why: Vec<String> = out
            .skipped
            .iter()
            .map(|(n, w)| format!("{n}: {w}"))
            .collect();
        return Err(BagError::MissingData(format!(
            "no figure could be drawn ({})",
            why.join("; ")
        )));
    }
    Ok(out)
}

/// [`RunFigures::read`] (one pass over the bag) then [`plot_run`].
pub fn plot_bag(
    bag: &Bag,
    dir: &Path,
    topics: &RunTopics,
    link_lengths: Option<[f64; 2]>,
) -> Result<PlotOutput> {
    let figures = RunFigures::read(bag, topics, link_lengths)?;
    plot_run(&figures, dir)
}
