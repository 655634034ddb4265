//! Same study file → same rows, bit for bit; parallel rows equal the serial ones.

mod common;
use common::*;

const SMALL: &str = "\
name: small
axes:
  controller: [rodr, rtomndr, pd]
  payload_kg: [0, 3]
  sigma_s: [0.001, 0.002]
  duration_s: 3
  seed: {from: 0, to: 1}
";

#[test]
fn rows_are_reproducible_and_parallel_equals_serial() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let study = write_study(tmp.path(), "small.yaml", SMALL);
    let study = study.to_str().expect("utf-8 path");
    let dirs: Vec<_> = ["serial", "parallel", "again"]
        .iter()
        .map(|d| tmp.path().join(d))
        .collect();
    let s = |i: usize| dirs[i].to_str().expect("utf-8 path").to_string();
    for (i, threads) in ["1", "0", "2"].iter().enumerate() {
        let r = rodr_study(&[
            study,
            "--out",
            &s(i),
            "--threads",
            threads,
            "--quiet",
            "--no-plots",
        ]);
        assert_eq!(r.code, Some(0), "stderr: {}", r.stderr);
        assert!(r.stdout.contains("study small: 24 runs"), "{}", r.stdout);
    }
    for file in ["rows.csv", "rows.jsonl"] {
        let serial = read(&dirs[0].join(file));
        assert_eq!(
            serial,
            read(&dirs[1].join(file)),
            "{file}: parallel != serial"
        );
        assert_eq!(
            serial,
            read(&dirs[2].join(file)),
            "{file}: second run differs"
        );
    }
    let rows = rows(&dirs[0]);
    assert_eq!(rows.len(), 24);
    // Grid order: controller outermost, seed innermost; rows numbered in that order.
    for (i, r) in rows.iter().enumerate() {
        assert_eq!(r["row"], i);
        assert_eq!(r["seed"], (i % 2) as u64);
    }
    assert_eq!(rows[0]["controller"], "rodr");
    assert_eq!(rows[8]["controller"], "rtomndr");
    assert_eq!(rows[16]["controller"], "pd");
    assert_eq!(rows[4]["payload_kg"], 3.0);
    assert_eq!(rows[2]["sigma_s"], 0.002);
    assert_eq!(rows[2]["samples"], 1500);
    // The axes really reach the runs: the payload and the seed change the outcome.
    let e = |i: usize| rows[i]["final_error_norm_m"].as_f64().expect("a number");
    assert_ne!(e(0), e(4), "payload 0 vs 3 kg gave the same run");
    assert_ne!(e(0), e(1), "seed 0 vs 1 gave the same run");
    // The CSV has the header and one line per run.
    let csv = read(&dirs[0].join("rows.csv"));
    assert_eq!(csv.lines().count(), 25);
    assert!(csv.starts_with("row,draw,controller,scenario,payload_kg,sigma_s"));
}

#[test]
fn monte_carlo_draws_are_reproducible_in_range_and_paired() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let text = "\
mode: monte_carlo
draws: 6
draw_seed: 42
axes:
  controller: [rodr, pd]
  payload_kg: {from: 0, to: 5}
  inductance_h: {from: 0.0005, to: 0.002}
  seed: {from: 0, to: 1000}
  duration_s: 2
";
    let study = write_study(tmp.path(), "mc.yaml", text);
    let study = study.to_str().expect("utf-8 path");
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    for (d, t) in [(&a, "1"), (&b, "2")] {
        let r = rodr_study(&[
            study,
            "--out",
            d.to_str().expect("path"),
            "--threads",
            t,
            "--quiet",
        ]);
        assert_eq!(r.code, Some(0), "stderr: {}", r.stderr);
    }
    assert_eq!(read(&a.join("rows.jsonl")), read(&b.join("rows.jsonl")));
    let rows = rows(&a);
    assert_eq!(rows.len(), 12);
    for (i, r) in rows.iter().enumerate() {
        assert_eq!(r["draw"], (i % 6) as u64);
        let p = r["payload_kg"].as_f64().expect("payload");
        let l = r["inductance_h"].as_f64().expect("inductance");
        assert!((0.0..=5.0).contains(&p) && (0.0005..=0.002).contains(&l));
        // Paired: the pd rows run the rodr rows' draws.
        let twin = &rows[(i + 6) % 12];
        assert_eq!(r["payload_kg"], twin["payload_kg"]);
        assert_eq!(r["seed"], twin["seed"]);
    }
    let payloads: std::collections::BTreeSet<String> =
        rows.iter().map(|r| r["payload_kg"].to_string()).collect();
    assert_eq!(payloads.len(), 6, "draws are distinct");
    assert!(a.join("error_vs_payload_kg.png").is_file());
}
