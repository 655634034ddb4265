//! `rodr-bag compare`: a run read from a bag, from a summary file and from the offline runner
//! gives the same figures; the table and figs. 7-8 are written; bad input exits 2 naming it.
#![allow(clippy::unwrap_used)]

use test_support::bag_tools as support;
use test_support::lockstep_bag as lockstep;

use support::run_rodr_bag as rodr_bag;

use std::path::Path;

use bags::compare;
use bags::report::ReportOptions;
use bags::Bag;
use closed_loop::offline;
use lockstep::Synth;

/// A PNG's width and height from its IHDR chunk.
fn png_size(path: &Path) -> (u32, u32) {
    let b = std::fs::read(path).unwrap();
    assert_eq!(
        &b[..8],
        b"\x89PNG\r\n\x1a\n",
        "{} is not a PNG",
        path.display()
    );
    assert_eq!(&b[12..16], b"IHDR");
    let be = |i: usize| u32::from_be_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]]);
    (be(16), be(20))
}

fn without_wall_time(mut s: closed_loop::run_summary::RunSummary) -> String {
    s.wall_time_s = 0.0;
    serde_json::to_string(&s).unwrap()
}

#[test]
fn a_bag_a_summary_file_and_the_offline_runner_give_the_same_run() {
    let d = tempfile::tempdir().unwrap();
    let sc = offline::scenario("paper-sim3").unwrap().with_duration(3.0);
    let want = offline::run(&sc, |_| {}).unwrap();
    assert_eq!(want.controller, "rtomndr");

    let bag_path = d.path().join("sim3.mcap");
    lockstep::write(&bag_path, &sc, &Synth::default());
    let bag = Bag::open(&bag_path).unwrap();
    let from_bag = compare::from_bag(&bag, "bag".into(), &ReportOptions::default()).unwrap();
    let from_offline = compare::from_offline(
        &compare::OfflineSpec::parse("paper-sim3").unwrap(),
        Some(3.0),
    )
    .unwrap();
    let summary_path = d.path().join("sim3.json");
    std::fs::write(&summary_path, serde_json::to_string(&want).unwrap() + "\n").unwrap();
    let from_file = compare::from_summary_file(&summary_path).unwrap();

    assert_eq!(from_file.len(), 1);
    assert_eq!(from_file[0].label, "sim3");
    assert!(from_file[0].series.is_none());
    for run in [&from_bag, &from_offline, &from_file[0]] {
        assert_eq!(
            without_wall_time(run.summary.clone()),
            without_wall_time(want.clone())
        );
        assert!(run.step_cost_ns.is_finite() && run.step_cost_ns > 0.0);
    }
    // The bag's error series (states paired with references) is the offline run's.
    let (b, o) = (
        from_bag.series.as_ref().unwrap(),
        from_offline.series.as_ref().unwrap(),
    );
    assert_eq!(b.error.len(), o.error.len());
    assert_eq!(b.error.len(), 3000);
    let (bmax, omax) = (b.error.y_range().unwrap().1, o.error.y_range().unwrap().1);
    assert!((bmax - omax).abs() <= 1e-12 * omax, "{bmax} vs {omax}");
    assert_eq!(b.voltages.len(), 2);
    for (bv, ov) in b.voltages.iter().zip(&o.voltages) {
        assert_eq!(bv.y_range(), ov.y_range());
    }
}

#[test]
fn compare_prints_the_table_and_draws_figures_7_and_8() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("figs");
    let (code, stdout, stderr) = rodr_bag(&[
        "compare",
        "--offline",
        "paper-sim1",
        "--offline",
        "paper-sim3",
        "--offline",
        "paper-sim1:pd",
        "--duration",
        "2",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, Some(0), "{stderr}");
    let header = stdout.lines().next().unwrap();
    for label in [
        "paper-sim1 (rodr)",
        "paper-sim3 (rtomndr)",
        "paper-sim1 (pd)",
    ] {
        assert!(header.contains(label), "{header}");
    }
    let row = |name: &str| {
        stdout
            .lines()
            .find(|l| l.starts_with(name))
            .unwrap_or_else(|| panic!("no row {name} in\n{stdout}"))
            .to_string()
    };
    let laws: Vec<String> = row("controller")
        .split_whitespace()
        .skip(1)
        .map(String::from)
        .collect();
    assert_eq!(laws, ["rodr", "rtomndr", "pd"]);
    // Two seconds are too short for RODR to reach the 1 mm tube (it settles at 7.9 s); RTOMNDR
    // reaches it within the first second.
    let settle = row("settle time");
    let cells: Vec<&str> = settle["settle time (|e| < 1 mm) [s]".len()..]
        .split("  ")
        .map(str::trim)
        .filter(|c| !c.is_empty())
        .collect();
    assert_eq!(cells[0], "not settled", "{settle}");
    let t: f64 = cells[1].parse().unwrap();
    assert!(t > 0.5 && t < 1.0, "{settle}");
    // The studies' chatter rule: the paper-faithful RTOMNDR bangs between the limits.
    let status: Vec<String> = row("status")
        .split("  ")
        .skip(1)
        .map(|c| c.trim().to_string())
        .filter(|c| !c.is_empty())
        .collect();
    assert_eq!(
        status,
        ["not settled", "chattering", "not settled"],
        "{stdout}"
    );
    row("controller step [ns]");
    row("RMS voltage step");
    assert_eq!(png_size(&out.join(compare::FIG7)), (1100, 560));
    assert_eq!(png_size(&out.join(compare::FIG8)), (1100, 760));

    let (code, json, stderr) = rodr_bag(&[
        "compare",
        "--offline",
        "paper-sim3",
        "--duration",
        "1",
        "--json",
    ]);
    assert_eq!(code, Some(0), "{stderr}");
    let v: serde_json::Value = serde_json::from_str(json.lines().next().unwrap()).unwrap();
    assert_eq!(v["controller"], "rtomndr");
    assert_eq!(v["label"], "paper-sim3 (rtomndr)");
    assert!(v["step_cost_ns"].as_f64().unwrap() > 0.0);
}

#[test]
fn compare_refuses_what_it_cannot_use_with_exit_2() {
    let d = tempfile::tempdir().unwrap();
    let bad = d.path().join("bad.json");
    std::fs::write(&bad, "{\"controller\": \"rodr\"}\n").unwrap();
    let bad_arg = bad.to_str().unwrap();
    let cases: [(&[&str], &str); 7] = [
        (&["compare"], "at least one RUN"),
        (&["compare", bad_arg], "bad.json:1: not a run summary"),
        (&["compare", "--offline", "paper-sim9"], "paper-sim9"),
        (&["compare", "--offline", "paper-sim1:lqr"], "lqr"),
        (
            &["compare", "--offline", "paper-sim1:rodr:fast"],
            "the options are lag and qpos=K",
        ),
        (
            &["compare", "--offline", "paper-sim1:rodr:qpos=-1"],
            "qpos=-1",
        ),
        (&["compare", "--bogus"], "--bogus"),
    ];
    for (args, what) in cases {
        let (code, _, stderr) = rodr_bag(args);
        assert_eq!(code, Some(2), "{args:?}: {stderr}");
        assert!(stderr.contains(what), "{args:?}: {stderr}");
    }
    // A damaged bag is an error of its own (exit 1), not a usage error.
    let junk = d.path().join("junk.mcap");
    std::fs::write(&junk, b"not an mcap file at all").unwrap();
    let (code, _, stderr) = rodr_bag(&["compare", junk.to_str().unwrap()]);
    assert_eq!(code, Some(1), "{stderr}");
    assert!(stderr.contains("junk.mcap"), "{stderr}");
}

#[test]
fn an_offline_variant_tells_the_law_what_its_label_says() {
    let spec = compare::OfflineSpec::parse("paper-sim1:rodr:lag,qpos=1024").unwrap();
    assert_eq!(spec.q_position_scale, Some(1024.0));
    let told = compare::from_offline(&spec, Some(3.0)).unwrap();
    assert_eq!(told.label, "paper-sim1 (rodr, lag, qpos=1024)");
    let plain = compare::from_offline(
        &compare::OfflineSpec::parse("paper-sim1").unwrap(),
        Some(3.0),
    )
    .unwrap();
    assert_eq!(plain.label, "paper-sim1 (rodr)");
    // The faster position weight brings the error down within the 3 s (1/32 s time constant);
    // the paper's Q (1 s) does not.
    assert!(told.summary.settle_time_s.is_some(), "{:?}", told.summary);
    assert!(plain.summary.settle_time_s.is_none(), "{:?}", plain.summary);
}
