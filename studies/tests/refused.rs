//! Bad study files and command lines are refused with exit code 2 and a message naming the key.

mod common;
use common::*;

fn refused(text: &str, expected: &str) {
    let tmp = tempfile::tempdir().expect("tempdir");
    let (r, out) = run_study(tmp.path(), "study.yaml", text);
    assert_eq!(r.code, Some(2), "{text:?}: stderr {}", r.stderr);
    assert!(
        r.stderr.contains(&format!("study.yaml: {expected}")),
        "{text:?}: expected `study.yaml: {expected}` in {:?}",
        r.stderr
    );
    assert!(!out.exists(), "{text:?}: a refused study wrote outputs");
}

#[test]
fn unknown_keys_are_refused() {
    refused("axis: {}\n", "unknown field `axis`");
    refused("axes: {sigma: [0.001]}\n", "axes: unknown field `sigma`");
    refused(
        "axes: {sigma_s: {from: 0.001, to: 0.002, stpes: 2}}\n",
        "axes.sigma_s.stpes: unknown key",
    );
}

#[test]
fn empty_lists_and_bad_ranges_are_refused() {
    refused("axes: {sigma_s: []}\n", "axes.sigma_s: empty list");
    refused(
        "axes: {sigma_s: {from: 0.001, to: 0.002, steps: 0}}\n",
        "axes.sigma_s.steps: must be >= 1",
    );
    refused(
        "axes: {payload_kg: {from: 3, to: 1, steps: 2}}\n",
        "axes.payload_kg: from 3 > to 1",
    );
    refused(
        "axes: {sigma_s: {from: .nan, to: 0.002, steps: 2}}\n",
        "axes.sigma_s.from: NaN: must be finite",
    );
    refused(
        "axes: {sigma_s: [.nan]}\n",
        "axes.sigma_s[0]: NaN: must be finite",
    );
    refused(
        "axes: {payload_kg: {from: 0, to: 1, step: 0}}\n",
        "axes.payload_kg.step: 0: must be finite and > 0",
    );
    refused(
        "axes: {payload_kg: {from: 0, to: 1}}\n",
        "axes.payload_kg: a range needs steps: N or step: S",
    );
    refused(
        "axes: {controller: {from: 0, to: 1, steps: 2}}\n",
        "axes.controller: a range is only for numeric axes",
    );
}

#[test]
fn out_of_range_values_are_refused() {
    refused(
        "axes: {sigma_s: [0.001, 0]}\n",
        "axes.sigma_s[1]: 0: σ must lie in (0, 1] s",
    );
    refused(
        "axes: {sigma_s: -0.001}\n",
        "axes.sigma_s: -0.001: σ must lie in (0, 1] s",
    );
    refused(
        "axes: {payload_kg: [-1]}\n",
        "axes.payload_kg[0]: -1: must be >= 0",
    );
    refused(
        "axes: {inductance_h: [0]}\n",
        "axes.inductance_h[0]: 0: must be > 0",
    );
    refused(
        "axes: {nominal_scale: [-0.5]}\n",
        "axes.nominal_scale[0]: -0.5: must be > 0",
    );
    refused(
        "axes: {disturbance_v: [-4]}\n",
        "axes.disturbance_v[0]: -4: must be >= 0",
    );
    refused(
        "axes: {duration_s: [0]}\n",
        "axes.duration_s[0]: 0: must lie in (0, 3600] s",
    );
    refused(
        "axes: {seed: [-1]}\n",
        "axes.seed[0]: -1: expected an integer >= 0",
    );
    refused(
        "axes: {seed: [1.5]}\n",
        "axes.seed[0]: 1.5: expected an integer >= 0",
    );
    refused(
        "axes: {controller: [rodr, lqr]}\n",
        "axes.controller[1]: `lqr`: not rodr, rtomndr or pd",
    );
    refused(
        "axes: {scenario: paper-sim9}\n",
        "axes.scenario: paper-sim9: unknown scenario",
    );
    refused(
        "axes: {compensate_delay: [yes please]}\n",
        "axes.compensate_delay[0]",
    );
    refused(
        "axes: {lag_model: [none, soon]}\n",
        "axes.lag_model[1]: `soon`: use none or armature",
    );
    refused(
        "axes: {lq_q_position_scale: [0]}\n",
        "axes.lq_q_position_scale[0]: 0: must be > 0",
    );
}

#[test]
fn per_row_checks_name_the_row_and_key() {
    refused(
        "axes: {sigma_s: [0.001, 0.0005], actuation_delay_s: 0.0008}\n",
        "row 1 (sigma_s=0.0005 actuation_delay_s=0.0008): axes.actuation_delay_s: 0.0008 is more than sigma_s = 0.0005",
    );
    // A delay off the plant's input grid (σ/10 = 0.1 ms) is refused, not rounded.
    refused(
        "axes: {actuation_delay_s: [0.0004, 0.00045]}\n",
        "row 1 (actuation_delay_s=0.00045): axes.actuation_delay_s: invalid plant parameter `actuation.delay_s`: 0.00045 s is not on the plant's input grid",
    );
    // The controller's own validation (ControllerParams::validate) runs on every row: a Q
    // position scale that overflows the paper's 1e8 to inf (row 1; 1e299, row 0, is fine).
    refused(
        "axes: {lq_q_position_scale: [1.0e299, 4.0e300]}\n",
        "row 1 (lq_q_position_scale=4e300): controller parameters: invalid parameter `lq.q_diag`: inf",
    );
    refused(
        "axes: {scenario: paper-sim2, disturbance_v: [4, .inf]}\n",
        "axes.disturbance_v[1]: inf: must be finite",
    );
}

#[test]
fn mode_keys_are_checked() {
    refused(
        "mode: monte_carlo\naxes: {seed: 1}\n",
        "draws: mode: monte_carlo needs draws: N",
    );
    refused(
        "draws: 5\naxes: {seed: 1}\n",
        "draws: only for mode: monte_carlo",
    );
    refused(
        "mode: sweep\naxes: {seed: 1}\n",
        "mode: `sweep`: use grid or monte_carlo",
    );
    refused(
        "mode: monte_carlo\ndraws: 3\naxes: {payload_kg: {from: 0, to: 1, steps: 3}}\n",
        "axes.payload_kg: steps, step and log are not used in mode: monte_carlo",
    );
}

#[test]
fn bad_command_lines_exit_2_with_usage() {
    let r = rodr_study(&["x.yaml", "--out", "/nonexistent/x", "--bogus"]);
    assert_eq!(r.code, Some(2));
    assert!(
        r.stderr.contains("--bogus") && r.stderr.contains("Usage: rodr-study"),
        "{}",
        r.stderr
    );
    let r = rodr_study(&["/nonexistent/study.yaml", "--out", "/tmp/never"]);
    assert_eq!(r.code, Some(2));
    assert!(
        r.stderr.contains("/nonexistent/study.yaml: "),
        "{}",
        r.stderr
    );
    let r = rodr_study(&[]);
    assert_eq!(r.code, Some(2));
}

#[test]
fn a_bad_chatter_rule_is_refused() {
    refused(
        "chatter: {saturated_fraction: 1.5}\naxes: {}\n",
        "chatter.saturated_fraction: 1.5: must lie in [0, 1]",
    );
    refused(
        "chatter: {rms_voltage_step_v: 0}\naxes: {}\n",
        "chatter.rms_voltage_step_v: 0: must be a finite number > 0 V",
    );
    refused(
        "chatter: {rms_step: 1}\naxes: {}\n",
        "chatter: unknown field `rms_step`",
    );
}
