//! The shipped layout (docs/foxglove/rodr.json) names only what rodr-view serves: every plotted
//! path is a channel of the view and a field its messages carry.
#![allow(clippy::unwrap_used)]

use serde_json::Value;

fn layout() -> Value {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../docs/foxglove/rodr.json");
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// The fields of an `ErrorSample` as the channel sends it.
fn error_fields() -> Vec<String> {
    let schema: Value = serde_json::from_str(rodr_view::derived::ERROR_SCHEMA).unwrap();
    schema["properties"]
        .as_object()
        .unwrap()
        .keys()
        .cloned()
        .collect()
}

/// The panels' ids named in the layout tree.
fn tree_ids(v: &Value, out: &mut Vec<String>) {
    match v {
        Value::String(s) => out.push(s.clone()),
        Value::Object(o) => {
            for k in ["first", "second"] {
                if let Some(c) = o.get(k) {
                    tree_ids(c, out);
                }
            }
        }
        _ => {}
    }
}

#[test]
fn every_plotted_path_is_served() {
    let l = layout();
    let fields = error_fields();
    let mut checked = 0;
    for (id, cfg) in l["configById"].as_object().unwrap() {
        for p in cfg["paths"].as_array().into_iter().flatten() {
            let path = p["value"].as_str().unwrap();
            let (topic, field) = path.split_once('.').unwrap();
            let field = field.split('[').next().unwrap();
            match topic {
                "/rodr_view/error" => assert!(fields.contains(&field.to_owned()), "{id}: {path}"),
                other => panic!("{id}: {path}: {other} is not a channel the layout should plot"),
            }
            checked += 1;
        }
    }
    assert!(checked >= 9, "{checked} paths");
    // Every plot is against the sample's time (t_s), not the receive time: a late delivery moves
    // no point.
    for (id, cfg) in l["configById"].as_object().unwrap() {
        if id.starts_with("Plot!") {
            assert_eq!(cfg["xAxisVal"], "custom", "{id}");
            assert_eq!(cfg["xAxisPath"]["value"], "/rodr_view/error.t_s", "{id}");
        }
    }
    let mut ids = Vec::new();
    tree_ids(&l["layout"], &mut ids);
    let mut configured: Vec<String> = l["configById"]
        .as_object()
        .unwrap()
        .keys()
        .cloned()
        .collect();
    ids.sort();
    configured.sort();
    assert_eq!(ids, configured, "the tree shows each configured panel once");
    assert_eq!(
        l["configById"]["RawMessages!stats"]["topicPath"],
        rodr_view::outlet::STATS_TOPIC
    );
}
