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
            .contains("1 ok, 1 not settled, 0 chattering, 2 diverged, 0 failed"),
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

#[test]
fn a_run_that_chatters_is_chattering_whatever_its_error_and_the_rule_is_the_study_files() {
    let tmp = tempfile::tempdir().expect("tempdir");
    // The paper-faithful RTOMNDR (no lag model, the default) at L = 2 mH: the voltage bangs between the
    // limits; RODR at the paper's L = 1 mH does not.
    let text = "\
axes:
  controller: [rodr, rtomndr]
  inductance_h: [0.001, 0.002]
  duration_s: 10
";
    let (r, out) = run_study(tmp.path(), "chatter.yaml", text);
    assert_eq!(r.code, Some(0), "stderr: {}", r.stderr);
    let first = rows(&out);
    let by = |c: &str, l: f64| {
        first
            .iter()
            .find(|r| r["controller"] == c && r["inductance_h"].as_f64() == Some(l))
            .expect("row")
    };
    let bang = by("rtomndr", 0.002);
    assert_eq!(bang["status"], "chattering", "{bang}");
    let reason = bang["reason"].as_str().expect("a reason");
    assert!(
        reason.contains("saturated") || reason.contains("RMS voltage step"),
        "{reason}"
    );
    assert_eq!(by("rodr", 0.001)["status"], "ok");
    assert!(r.stdout.contains(" chattering,"), "{}", r.stdout);
    assert!(r.stdout.contains(" chat "), "{}", r.stdout);
    // The rule is the study file's: with limits no run reaches, the same run is not chattering.
    let lax = format!("chatter:\n  saturated_fraction: 1.0\n  rms_voltage_step_v: 1000\n{text}");
    let tmp2 = tempfile::tempdir().expect("tempdir");
    let (r, out) = run_study(tmp2.path(), "lax.yaml", &lax);
    assert_eq!(r.code, Some(0), "stderr: {}", r.stderr);
    let lax_rows = rows(&out);
    assert!(
        lax_rows.iter().all(|r| r["status"] != "chattering"),
        "{lax_rows:?}"
    );
}
