//! The summary table on stdout: per controller and per value of each swept axis, the median and
//! max of the last period's max error norm, of the settle time, and the failures.

use crate::run::{Job, Outcome, Status};
use crate::study_file::{AxisKey, AxisSpec, AxisValue, Study};
use std::fmt::Write;

/// Figures of a group of runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stats {
    pub runs: usize,
    /// Runs whose status is not `ok` (chattering ones included).
    pub failed: usize,
    /// Of them, the `chattering` runs.
    pub chattering: usize,
    pub error_median_m: f64,
    pub error_max_m: f64,
    pub settle_median_s: f64,
    pub settle_max_s: f64,
}

/// The median of finite values (NaN when there is none).
pub fn median(mut v: Vec<f64>) -> f64 {
    v.retain(|x| x.is_finite());
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        (v[n / 2 - 1] + v[n / 2]) / 2.0
    }
}

fn max(v: &[f64]) -> f64 {
    v.iter()
        .copied()
        .filter(|x| x.is_finite())
        .fold(f64::NAN, f64::max)
}

/// The last period's max error norm of a run (NaN if it has none or it is not finite).
pub fn error_of(o: &Outcome) -> f64 {
    o.summary
        .as_ref()
        .map_or(f64::NAN, |s| s.max_error_norm_last_period_m)
}

/// Stats over the runs `pick` selects.
pub fn stats<'a>(rows: impl Iterator<Item = (&'a Job, &'a Outcome)>) -> Stats {
    let (mut e, mut s) = (Vec::new(), Vec::new());
    let (mut runs, mut failed, mut chattering) = (0, 0, 0);
    for (_, o) in rows {
        runs += 1;
        if o.status != Status::Ok {
            failed += 1;
        }
        if o.status == Status::Chattering {
            chattering += 1;
        }
        e.push(error_of(o));
        if let Some(t) = o.summary.as_ref().and_then(|s| s.settle_time_s) {
            s.push(t);
        }
    }
    Stats {
        runs,
        failed,
        chattering,
        error_median_m: median(e.clone()),
        error_max_m: max(&e),
        settle_median_s: median(s.clone()),
        settle_max_s: max(&s),
    }
}

/// The groups of the study (controller, and any swept non-numeric axis), in order of first
/// appearance.
pub fn controllers(jobs: &[Job]) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for j in jobs {
        if !out.contains(&j.group) {
            out.push(j.group.clone());
        }
    }
    out
}

/// The axes of the table: listed with more than one value, not the controller or the seed.
pub fn table_axes(study: &Study) -> Vec<(AxisKey, Vec<AxisValue>)> {
    study
        .axes
        .iter()
        .filter_map(|(k, s)| match s {
            AxisSpec::List(v) if v.len() > 1 && k.is_numeric() && *k != AxisKey::Seed => {
                Some((*k, v.clone()))
            }
            _ => None,
        })
        .collect()
}

/// A number with 3 significant digits, trailing zeros trimmed (0.00025, 1.5, 40).
pub fn num(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let decimals = (2 - x.abs().log10().floor() as i64).clamp(0, 12) as usize;
    let s = format!("{x:.decimals$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

fn short(v: &AxisValue) -> String {
    v.as_f64().map_or_else(|| v.to_string(), num)
}

fn sci(x: f64) -> String {
    if x.is_finite() {
        format!("{x:.3e}")
    } else {
        "-".into()
    }
}

fn secs(x: f64) -> String {
    if x.is_finite() {
        format!("{x:.3}")
    } else {
        "-".into()
    }
}

fn line(out: &mut String, axis: &str, value: &str, (ctrl, w): (&str, usize), s: &Stats) {
    let _ = writeln!(
        out,
        "{axis:<18} {value:>10} {ctrl:<w$} {:>5} {:>5} {:>5} {:>11} {:>11} {:>8} {:>8}",
        s.runs,
        s.failed,
        s.chattering,
        sci(s.error_median_m),
        sci(s.error_max_m),
        secs(s.settle_median_s),
        secs(s.settle_max_s)
    );
}

/// The table as text.
pub fn render(study: &Study, jobs: &[Job], outcomes: &[Outcome]) -> String {
    let mut out = String::new();
    let ctrls = controllers(jobs);
    let w = ctrls
        .iter()
        .map(|c| c.chars().count())
        .max()
        .unwrap_or(0)
        .max(8);
    let _ = writeln!(
        out,
        "{:<18} {:>10} {:<w$} {:>5} {:>5} {:>5} {:>11} {:>11} {:>8} {:>8}",
        "axis",
        "value",
        "law",
        "runs",
        "fail",
        "chat",
        "e_last med",
        "e_last max",
        "settle~",
        "settle^"
    );
    let rows = || jobs.iter().zip(outcomes.iter());
    for c in &ctrls {
        let s = stats(rows().filter(|(j, _)| &j.group == c));
        line(&mut out, "(all)", "", (c, w), &s);
    }
    for (key, values) in table_axes(study) {
        for v in &values {
            for c in &ctrls {
                let s = stats(rows().filter(|(j, _)| &j.group == c && j.point.get(key) == Some(v)));
                line(&mut out, key.name(), &short(v), (c, w), &s);
            }
        }
    }
    let _ = writeln!(
        out,
        "e_last: max |P_d - P| over the last period [m]; settle~/^: median/max settle time [s] \
         of the settled runs; fail: runs not ok (not settled, chattering, diverged or failed); \
         chat: of them chattering (saturated or a large voltage step after 1 s)"
    );
    out
}
