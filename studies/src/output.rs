//! The study's outputs: `rows.csv`, `rows.jsonl` (one row per run: axis values, status, reason,
//! the run summary's fields), `timing.csv`, and the summary table printed on stdout.
//!
//! Rows are bit-for-bit reproducible: they leave out the summary's `wall_time_s` (it goes to
//! `timing.csv`) and the summary fields the axis columns already give (scenario, controller,
//! sigma_s, seed; duration_s is the axis value, `samples` the sample count).

use crate::run::{Job, Outcome, Status};
use serde::ser::{SerializeMap, Serializer};
use serde_json::Value;
use std::io::Write;
use std::path::Path;

/// The run summary's fields in the rows, with their width (2 = a per-joint pair, `_1`/`_2` in CSV).
pub const SUMMARY_FIELDS: &[(&str, usize)] = &[
    ("samples", 1),
    ("disturbance", 1),
    ("final_error_norm_m", 1),
    ("max_error_norm_last_period_m", 1),
    ("settle_time_s", 1),
    ("max_abs_error_x_after_10s_m", 1),
    ("max_abs_error_y_after_10s_m", 1),
    ("rms_error_norm_after_10s_m", 1),
    ("max_abs_voltage_v", 2),
    ("rms_voltage_step_v", 2),
    ("saturated_samples", 1),
    ("saturated_samples_after_1s", 1),
    ("max_error_norm_m", 1),
    ("non_finite_samples", 1),
    ("period_s", 1),
];

/// Summary fields the rows leave out (given by the axis columns, or not reproducible).
pub const SUMMARY_FIELDS_LEFT_OUT: &[&str] = &[
    "scenario",
    "controller",
    "sigma_s",
    "seed",
    "duration_s",
    "wall_time_s",
];

/// One row as ordered (column, value) pairs.
pub fn row_entries(job: &Job, outcome: &Outcome) -> Vec<(&'static str, Value)> {
    let r = &job.resolved;
    let mut e: Vec<(&'static str, Value)> = vec![
        ("row", job.point.index.into()),
        ("draw", job.point.draw.map_or(Value::Null, Value::from)),
        ("controller", r.controller.clone().into()),
        ("scenario", r.scenario.clone().into()),
        ("payload_kg", r.payload_kg.into()),
        ("sigma_s", r.sigma_s.into()),
        ("inductance_h", r.inductance_h.into()),
        ("nominal_scale", r.nominal_scale.into()),
        ("nominal_fields", r.nominal_fields.clone().into()),
        ("disturbance_v", r.disturbance_v.into()),
        ("actuation_delay_s", r.actuation_delay_s.into()),
        ("compensate_delay", r.compensate_delay.into()),
        ("lag_model", r.lag_model.clone().into()),
        ("known_lag_s", r.known_lag_s.into()),
        ("lq_q_position_scale", r.lq_q_position_scale.into()),
        ("duration_s", r.duration_s.into()),
        ("seed", r.seed.into()),
        ("status", outcome.status.name().into()),
        (
            "reason",
            outcome.reason.clone().map_or(Value::Null, Value::from),
        ),
    ];
    let summary = outcome
        .summary
        .as_ref()
        .and_then(|s| serde_json::to_value(s).ok());
    for (name, _) in SUMMARY_FIELDS {
        let v = summary
            .as_ref()
            .and_then(|s| s.get(*name))
            .cloned()
            .unwrap_or(Value::Null);
        e.push((name, v));
    }
    e
}

struct Ordered<'a>(&'a [(&'static str, Value)]);

impl serde::Serialize for Ordered<'_> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut m = s.serialize_map(Some(self.0.len()))?;
        for (k, v) in self.0 {
            m.serialize_entry(k, v)?;
        }
        m.end()
    }
}

fn width(name: &str) -> usize {
    SUMMARY_FIELDS
        .iter()
        .find(|(n, _)| *n == name)
        .map_or(1, |(_, w)| *w)
}

fn csv_header(entries: &[(&'static str, Value)]) -> String {
    let mut cols = Vec::new();
    for (name, _) in entries {
        match width(name) {
            1 => cols.push(name.to_string()),
            w => (1..=w).for_each(|i| cols.push(format!("{name}_{i}"))),
        }
    }
    cols.join(",")
}

fn csv_cell(v: &Value) -> String {
    match v {
        Value::Null => String::new(),
        Value::String(s) if s.contains([',', '"', '\n']) => {
            format!("\"{}\"", s.replace('"', "\"\""))
        }
        Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

fn csv_line(entries: &[(&'static str, Value)]) -> String {
    let mut cells = Vec::new();
    for (name, v) in entries {
        match (width(name), v) {
            (1, v) => cells.push(csv_cell(v)),
            (w, Value::Array(a)) => {
                (0..w).for_each(|i| cells.push(a.get(i).map(csv_cell).unwrap_or_default()))
            }
            (w, _) => (0..w).for_each(|_| cells.push(String::new())),
        }
    }
    cells.join(",")
}

fn create(path: &Path) -> Result<std::io::BufWriter<std::fs::File>, String> {
    std::fs::File::create(path)
        .map(std::io::BufWriter::new)
        .map_err(|e| format!("cannot create {}: {e}", path.display()))
}

/// Writes rows.csv, rows.jsonl and timing.csv into `dir`.
pub fn write_rows(dir: &Path, jobs: &[Job], outcomes: &[Outcome]) -> Result<(), String> {
    let werr = |p: &Path| {
        let p = p.to_owned();
        move |e: std::io::Error| format!("writing {} failed: {e}", p.display())
    };
    let (csv_p, jsonl_p, time_p) = (
        dir.join("rows.csv"),
        dir.join("rows.jsonl"),
        dir.join("timing.csv"),
    );
    let (mut csv, mut jsonl, mut timing) = (create(&csv_p)?, create(&jsonl_p)?, create(&time_p)?);
    writeln!(timing, "row,wall_time_s").map_err(werr(&time_p))?;
    for (i, (job, outcome)) in jobs.iter().zip(outcomes).enumerate() {
        let entries = row_entries(job, outcome);
        if i == 0 {
            writeln!(csv, "{}", csv_header(&entries)).map_err(werr(&csv_p))?;
        }
        writeln!(csv, "{}", csv_line(&entries)).map_err(werr(&csv_p))?;
        let line = serde_json::to_string(&Ordered(&entries)).map_err(|e| e.to_string())?;
        writeln!(jsonl, "{line}").map_err(werr(&jsonl_p))?;
        let wall = outcome.summary.as_ref().map(|s| s.wall_time_s.to_string());
        writeln!(timing, "{},{}", job.point.index, wall.unwrap_or_default())
            .map_err(werr(&time_p))?;
    }
    for (w, p) in [
        (&mut csv, &csv_p),
        (&mut jsonl, &jsonl_p),
        (&mut timing, &time_p),
    ] {
        w.flush().map_err(werr(p))?;
    }
    Ok(())
}

/// Counts of each status: ok, not settled, chattering, diverged, failed.
pub fn status_counts(outcomes: &[Outcome]) -> [usize; 5] {
    let mut c = [0; 5];
    for o in outcomes {
        let i = match o.status {
            Status::Ok => 0,
            Status::NotSettled => 1,
            Status::Chattering => 2,
            Status::Diverged => 3,
            Status::Failed => 4,
        };
        c[i] += 1;
    }
    c
}
