//! Runs that do not make it are rows with a status and a reason, never a crash; rows keep order.

mod common;
use common::*;

#[test]
fn diverging_and_unsettled_rows_are_marked_and_the_study_completes() {
    let tmp = tempfile::tempdir().expect("tempdir");
    // A disturbance of 1e300 V at the terminals (after the limiter) drives the currents past
    // f64's range in the first period: the plant's state goes non-finite, `diverged`. (The
    // plant's RK4 step follows the armature's L/R, so σ no longer makes it unstable.)
    // pd with the paper's gains stays ~5 cm off the path: `not_settled`.
    // rodr at σ = 1 ms over 10 s: `ok`.
    let text = "\
axes:
  controller: [rodr, pd]
  disturbance_v: [4, 1e300]
  duration_s: 10
";
    let (r, out) = run_study(tmp.path(), "fail.yaml", text);
    assert_eq!(r.code, Some(0), "stderr: {}", r.stderr);
    assert!(r.stdout.contains("4 runs"), "{}", r.stdout);
    assert!(
        r.stdout
            .contains("1 ok, 1 not settled, 2 diverged, 0 failed"),
        "{}",
        r.stdout
    );
    let rows = rows(&out);
    let status: Vec<&str> = rows
        .iter()
        .map(|r| r["status"].as_str().expect("status"))
        .collect();
    assert_eq!(status, ["ok", "diverged", "not_settled", "diverged"]);
    for i in [1, 3] {
        let reason = rows[i]["reason"].as_str().expect("a reason");
        assert!(reason.contains("non-finite"), "{reason}");
        assert!(rows[i]["max_error_norm_last_period_m"].is_null());
    }
    assert!(rows[0]["settle_time_s"].as_f64().is_some());
    assert!(rows[2]["settle_time_s"].is_null());
    assert!(rows[2]["final_error_norm_m"].as_f64().expect("final error") > 1e-3);
    let csv = read(&out.join("rows.csv"));
    assert!(csv
        .lines()
        .nth(2)
        .expect("row 1")
        .contains(",diverged,plant: plant state became non-finite"));
}
