//! A study in shards, for a batch scheduler's array job: `rodr-study FILE --shard K/N --out DIR`
//! runs a contiguous slice of the study's rows — the same rows for the same K/N whatever the
//! machine or thread count; the N slices are disjoint and together the whole study — and writes
//! beside the slice's rows `shard.json` (the manifest: the tool, the study's text, K, N, the row
//! range) and `outcomes.jsonl` (each run's outcome, its summary's floats written so that they
//! read back bit for bit). `rodr-study merge DIR... --out DIR` checks the manifests (one study,
//! one tool, every shard once) before it writes anything, and writes the outputs a single run of
//! the study writes: the same `rows.csv` and `rows.jsonl` byte for byte, the same table and plots.

use crate::run::{Outcome, Status};
use closed_loop::run_summary::RunSummary;
use serde::{Deserialize, Serialize};
use std::io::Write;
use std::ops::Range;
use std::path::{Path, PathBuf};

/// The manifest's file name in a shard's directory.
pub const MANIFEST: &str = "shard.json";
/// The outcomes' file name in a shard's directory.
pub const OUTCOMES: &str = "outcomes.jsonl";

/// Shard K of N.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ShardSpec {
    pub k: usize,
    pub n: usize,
}

impl ShardSpec {
    /// From `K/N` with 0 ≤ K < N.
    pub fn parse(text: &str) -> Result<Self, String> {
        let bad = || format!("--shard {text}: use K/N with 0 <= K < N (e.g. 0/4)");
        let (k, n) = text.split_once('/').ok_or_else(bad)?;
        let (k, n): (usize, usize) = (
            k.trim().parse().map_err(|_| bad())?,
            n.trim().parse().map_err(|_| bad())?,
        );
        if n == 0 || k >= n {
            return Err(bad());
        }
        Ok(ShardSpec { k, n })
    }

    /// The rows of this shard of a study of `rows` rows: [⌊rows·K/N⌋, ⌊rows·(K+1)/N⌋).
    pub fn range(&self, rows: usize) -> Range<usize> {
        let at = |k: usize| (rows as u128 * k as u128 / self.n as u128) as usize;
        at(self.k)..at(self.k + 1)
    }
}

/// What a shard says of itself.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// `rodr-study <version>`: shards of different builds do not merge.
    pub tool: String,
    /// The study's name and its file's text, as run.
    pub study_name: String,
    pub study_text: String,
    pub shard: usize,
    pub shards: usize,
    /// Rows of the whole study, and this shard's [first, end).
    pub rows: usize,
    pub first_row: usize,
    pub end_row: usize,
}

/// The tool field of a manifest written by this build.
pub fn tool() -> String {
    format!("rodr-study {}", env!("CARGO_PKG_VERSION"))
}

/// One run's outcome as stored.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Stored {
    row: usize,
    status: Status,
    reason: Option<String>,
    summary: Option<RunSummary>,
}

/// Writes `shard.json` and `outcomes.jsonl` of a shard whose rows start at `manifest.first_row`.
pub fn write_shard(dir: &Path, manifest: &Manifest, outcomes: &[Outcome]) -> Result<(), String> {
    let io = |p: &Path, e: std::io::Error| format!("cannot write {}: {e}", p.display());
    let path = dir.join(OUTCOMES);
    let mut w = std::io::BufWriter::new(std::fs::File::create(&path).map_err(|e| io(&path, e))?);
    for (i, o) in outcomes.iter().enumerate() {
        let stored = Stored {
            row: manifest.first_row + i,
            status: o.status,
            reason: o.reason.clone(),
            summary: o.summary.clone(),
        };
        let line = serde_json::to_string(&stored).map_err(|e| e.to_string())?;
        writeln!(w, "{line}").map_err(|e| io(&path, e))?;
    }
    w.flush().map_err(|e| io(&path, e))?;
    let path = dir.join(MANIFEST);
    let text = serde_json::to_string_pretty(manifest).map_err(|e| e.to_string())?;
    std::fs::write(&path, text + "\n").map_err(|e| io(&path, e))
}

/// The study (its name and text) and every row's outcome, in row order, from the shards in
/// `dirs`; an error names the directory or shard at fault.
pub fn read_shards(dirs: &[PathBuf]) -> Result<(String, String, Vec<Outcome>), String> {
    let mut shards: Vec<(Manifest, &PathBuf)> = Vec::new();
    for d in dirs {
        shards.push((read_manifest(d)?, d));
    }
    let (first, first_dir) = shards
        .first()
        .ok_or("merge: give the shards' directories")?;
    for (m, d) in &shards {
        let differs = |what: &str| {
            format!(
                "{}: {what} differs from {}'s: not shards of one run",
                d.display(),
                first_dir.display()
            )
        };
        if m.tool != first.tool {
            return Err(differs(&format!(
                "the tool ({} against {})",
                m.tool, first.tool
            )));
        }
        if m.study_text != first.study_text || m.study_name != first.study_name {
            return Err(differs("the study file"));
        }
        if (m.shards, m.rows) != (first.shards, first.rows) {
            return Err(differs("the shard count or row count"));
        }
    }
    let spec_n = first.shards;
    let mut by_k: Vec<Option<&(Manifest, &PathBuf)>> = vec![None; spec_n];
    for s in &shards {
        let k = s.0.shard;
        let expected = ShardSpec { k, n: spec_n }.range(first.rows);
        if k >= spec_n || (s.0.first_row..s.0.end_row) != expected {
            return Err(format!(
                "{}: shard {k}/{spec_n} has a wrong row range",
                s.1.display()
            ));
        }
        if let Some(other) = by_k[k] {
            return Err(format!(
                "shard {k}/{spec_n} given twice: {} and {}",
                other.1.display(),
                s.1.display()
            ));
        }
        by_k[k] = Some(s);
    }
    let missing: Vec<String> = (0..spec_n)
        .filter(|k| by_k[*k].is_none())
        .map(|k| format!("{k}/{spec_n}"))
        .collect();
    if !missing.is_empty() {
        return Err(format!(
            "missing shard(s) {}: run them, then merge",
            missing.join(", ")
        ));
    }
    let mut outcomes = Vec::with_capacity(first.rows);
    for (m, d) in by_k.into_iter().flatten() {
        outcomes.extend(read_outcomes(d, m)?);
    }
    Ok((first.study_name.clone(), first.study_text.clone(), outcomes))
}

fn read_manifest(dir: &Path) -> Result<Manifest, String> {
    let path = dir.join(MANIFEST);
    let text = std::fs::read_to_string(&path)
        .map_err(|e| format!("{}: {e} (not a shard's directory?)", path.display()))?;
    serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))
}

fn read_outcomes(dir: &Path, m: &Manifest) -> Result<Vec<Outcome>, String> {
    let path = dir.join(OUTCOMES);
    let text = std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let s: Stored =
            serde_json::from_str(line).map_err(|e| format!("{}:{}: {e}", path.display(), i + 1))?;
        if s.row != m.first_row + i {
            return Err(format!(
                "{}:{}: row {} out of order",
                path.display(),
                i + 1,
                s.row
            ));
        }
        out.push(Outcome {
            status: s.status,
            reason: s.reason,
            summary: s.summary,
        });
    }
    if out.len() != m.end_row - m.first_row {
        return Err(format!(
            "{}: {} rows, the manifest says {} (an interrupted shard: run it again)",
            path.display(),
            out.len(),
            m.end_row - m.first_row
        ));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_tile_the_rows_disjointly_whatever_the_counts() {
        for rows in [0, 1, 7, 100, 1001] {
            for n in 1..=9 {
                let mut next = 0;
                for k in 0..n {
                    let r = ShardSpec { k, n }.range(rows);
                    assert_eq!(r.start, next, "{rows} rows, {k}/{n}");
                    next = r.end;
                }
                assert_eq!(next, rows);
            }
        }
        assert!(ShardSpec::parse("4/4").is_err());
        assert!(ShardSpec::parse("0/0").is_err());
        assert!(ShardSpec::parse("x/2").is_err());
        assert_eq!(ShardSpec::parse("1/3"), Ok(ShardSpec { k: 1, n: 3 }));
    }
}
