//! A study run in shards and merged gives the single run's outputs byte for byte; a merge of an
//! incomplete, duplicated, mixed or interrupted set of shards is refused before anything is
//! written, naming the shard.

mod common;
use common::*;
use std::path::{Path, PathBuf};

const STUDY: &str = "\
name: sharded
axes:
  controller: [rodr, pd]
  inductance_h: [0.0005, 0.001]
  duration_s: 2
  seed: {from: 0, to: 2}
";

fn s(p: &Path) -> &str {
    p.to_str().expect("path")
}

/// Runs shard k/n of `study` into `dir/s{k}` (one thread for odd k, two for even: the rows must
/// not care).
fn shard(study: &Path, dir: &Path, k: usize, n: usize) -> PathBuf {
    let out = dir.join(format!("s{k}"));
    let threads = if k.is_multiple_of(2) { "2" } else { "1" };
    let r = rodr_study(&[
        s(study),
        "--shard",
        &format!("{k}/{n}"),
        "--threads",
        threads,
        "--out",
        s(&out),
        "--quiet",
    ]);
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    out
}

fn merge(dirs: &[&Path], out: &Path) -> Ran {
    let mut args = vec!["merge"];
    args.extend(dirs.iter().map(|d| s(d)));
    args.extend(["--out", s(out)]);
    rodr_study(&args)
}

fn bytes(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

#[test]
fn four_shards_merge_into_the_single_runs_outputs_byte_for_byte() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let study = write_study(tmp.path(), "sharded.yaml", STUDY);
    let single = tmp.path().join("single");
    let r = rodr_study(&[s(&study), "--out", s(&single), "--quiet"]);
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    let shards: Vec<PathBuf> = (0..4).map(|k| shard(&study, tmp.path(), k, 4)).collect();
    // Every shard holds its slice only: 12 rows, 3 each.
    for d in &shards {
        assert_eq!(
            String::from_utf8_lossy(&bytes(&d.join("rows.csv")))
                .lines()
                .count(),
            4
        );
    }
    let merged = tmp.path().join("merged");
    let dirs: Vec<&Path> = shards.iter().rev().map(PathBuf::as_path).collect();
    let m = merge(&dirs, &merged);
    assert_eq!(m.code, Some(0), "{}", m.stderr);
    for f in ["rows.csv", "rows.jsonl", "error_vs_inductance_h.png"] {
        assert!(
            bytes(&single.join(f)) == bytes(&merged.join(f)),
            "{f} differs"
        );
    }
    // The same table, below the first line (timings there).
    let table = |t: &str, dir: &Path| {
        t.lines()
            .skip(1)
            .map(|l| l.replace(s(dir), "OUT"))
            .collect::<Vec<_>>()
    };
    assert_eq!(table(&r.stdout, &single), table(&m.stdout, &merged));
    assert!(
        m.stdout.contains("12 runs merged from 4 shards"),
        "{}",
        m.stdout
    );
}

#[test]
fn an_incomplete_duplicated_mixed_or_interrupted_set_is_refused_and_nothing_is_written() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let study = write_study(tmp.path(), "sharded.yaml", STUDY);
    let sh: Vec<PathBuf> = (0..3).map(|k| shard(&study, tmp.path(), k, 3)).collect();
    let other_dir = tmp.path().join("other");
    std::fs::create_dir_all(&other_dir).expect("dir");
    let other = write_study(&other_dir, "sharded.yaml", &STUDY.replace("to: 2", "to: 1"));
    let foreign = shard(&other, &other_dir, 1, 3);
    let out = tmp.path().join("merged");
    let cases: [(Vec<&Path>, &str); 3] = [
        (vec![&sh[0], &sh[2]], "missing shard(s) 1/3"),
        (
            vec![&sh[0], &sh[1], &sh[1], &sh[2]],
            "shard 1/3 given twice",
        ),
        (vec![&sh[0], &foreign, &sh[2]], "the study file differs"),
    ];
    for (dirs, why) in cases {
        let r = merge(&dirs, &out);
        assert_eq!(r.code, Some(2), "{why}: {}", r.stderr);
        assert!(r.stderr.contains(why), "{why}: {}", r.stderr);
        assert!(
            !out.exists(),
            "{why}: a refused merge wrote {}",
            out.display()
        );
    }
    // A shard killed mid-write: fewer outcomes than its manifest's rows.
    let outcomes = sh[1].join("outcomes.jsonl");
    let text = String::from_utf8_lossy(&bytes(&outcomes)).into_owned();
    let cut: Vec<&str> = text.lines().take(1).collect();
    std::fs::write(&outcomes, cut.join("\n") + "\n").expect("truncate");
    let r = merge(&[&sh[0], &sh[1], &sh[2]], &out);
    assert_eq!(r.code, Some(2), "{}", r.stderr);
    assert!(r.stderr.contains("run it again"), "{}", r.stderr);
    assert!(!out.exists());
    // Bad shard specs are usage errors.
    for bad in ["3/3", "1/0", "one/two"] {
        let r = rodr_study(&[s(&study), "--shard", bad, "--out", s(&out)]);
        assert_eq!(r.code, Some(2), "{bad}: {}", r.stderr);
        assert!(r.stderr.contains("--shard"), "{bad}: {}", r.stderr);
    }
}
