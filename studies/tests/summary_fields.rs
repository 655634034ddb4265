//! The rows carry every field of the run summary (or say why one is left out).

use rodr_study::output::{SUMMARY_FIELDS, SUMMARY_FIELDS_LEFT_OUT};

#[test]
fn every_run_summary_field_is_in_the_rows_or_deliberately_left_out() {
    let s = closed_loop::offline::scenario("paper-sim1")
        .expect("scenario")
        .with_duration(0.05);
    let summary = closed_loop::offline::run(&s, |_| {}).expect("a short run");
    let v = serde_json::to_value(&summary).expect("json");
    let keys: std::collections::BTreeSet<&str> = v
        .as_object()
        .expect("an object")
        .keys()
        .map(String::as_str)
        .collect();
    let ours: std::collections::BTreeSet<&str> = SUMMARY_FIELDS
        .iter()
        .map(|(k, _)| *k)
        .chain(SUMMARY_FIELDS_LEFT_OUT.iter().copied())
        .collect();
    assert_eq!(keys, ours);
    for (k, w) in SUMMARY_FIELDS {
        let n = v[*k].as_array().map_or(1, Vec::len);
        assert_eq!(n, *w, "{k}");
    }
}
