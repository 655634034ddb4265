//! `nominal_scale` and `nominal_fields`: which nominal-model error reaches the controller.

mod common;
use common::*;

fn finals(fields: &str) -> Vec<f64> {
    let tmp = tempfile::tempdir().expect("tempdir");
    let text = format!(
        "{fields}axes:\n  controller: rodr\n  nominal_scale: [0.5, 1, 2]\n  duration_s: 3\n"
    );
    let (r, out) = run_study(tmp.path(), "n.yaml", &text);
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    rows(&out)
        .iter()
        .map(|r| r["final_error_norm_m"].as_f64().expect("a number"))
        .collect()
}

/// RODR's nominal model in joint coordinates only has ratios of the six fields (r̂K̂_m/(Ĵ_m R̂)
/// and the velocity gain): a common scale leaves it unchanged, and for the power-of-two scales
/// used here (exact in floating point) the run bit for bit the same (other scales: to rounding,
/// relative differences ~1e-11).
#[test]
fn a_common_scale_of_all_six_fields_leaves_rodr_unchanged() {
    let all = finals("");
    assert_eq!(all[0], all[1]);
    assert_eq!(all[2], all[1]);
}

#[test]
fn scaling_the_rotor_inertia_alone_changes_the_run() {
    let j = finals("nominal_fields: [rotor_inertia]\n");
    assert_ne!(j[0], j[1]);
    assert_ne!(j[2], j[1]);
    assert_eq!(j[1], finals("")[1], "scale 1 is the paper's nominal model");
}

#[test]
fn bad_nominal_fields_are_refused() {
    let tmp = tempfile::tempdir().expect("tempdir");
    for (text, want) in [
        (
            "nominal_fields: [inertia]\naxes: {seed: 0}\n",
            "n.yaml: nominal_fields[0]: `inertia`: not one of",
        ),
        (
            "nominal_fields: []\naxes: {seed: 0}\n",
            "n.yaml: nominal_fields: empty list",
        ),
    ] {
        let study = write_study(tmp.path(), "n.yaml", text);
        let r = rodr_study(&[study.to_str().expect("path"), "--check"]);
        assert_eq!(r.code, Some(2));
        assert!(r.stderr.contains(want), "{}", r.stderr);
    }
}
