//! docs/PARAMETERS.md is generated from the nodes' declared parameters (`declared()`: name, type,
//! default) and their own change rules (`check_change`: fixed after start or not), so a parameter
//! added to the code and not to the docs fails here. `RODR_BLESS=1 cargo test -p system_tests
//! --test parameter_docs` writes the file anew.
#![allow(clippy::unwrap_used)]

use std::collections::BTreeMap;
use std::path::Path;

type Declared = Vec<(String, rodr_ros::ParamValue)>;
type CheckChange = fn(
    &BTreeMap<String, rodr_ros::ParamValue>,
    &str,
    &rodr_ros::ParamValue,
) -> Result<BTreeMap<String, rodr_ros::ParamValue>, String>;

/// One node's table: each declared parameter, its type, default and whether it may change.
fn table(out: &mut String, node: &str, declared: Declared, check: CheckChange) {
    let defaults: BTreeMap<_, _> = declared.iter().cloned().collect();
    out.push_str(&format!(
        "\n## `{node}`\n\nMeanings and units: `{node} --help`.\n\n"
    ));
    out.push_str("| parameter | type | default | at run time |\n|---|---|---|---|\n");
    for (name, value) in &declared {
        let when = match check(&defaults, name, value) {
            Err(e) if e.contains("fixed after start") => "fixed after start",
            _ => "settable (`ros2 param set`)",
        };
        let shown = value.to_string().replace('|', "\\|");
        out.push_str(&format!(
            "| `{name}` | {} | `{shown}` | {when} |\n",
            value.type_name()
        ));
    }
}

fn generated() -> String {
    let mut out = String::from(
        "# Parameters\n\nGenerated from the nodes' code (`system_tests/tests/parameter_docs.rs`; a \
         test fails when this file and the code differ). Set them as ROS 2 parameters: \
         `--ros-args -p NAME:=VALUE` or `--params-file FILE` (examples in \
         `launch_scripts/params/`).\n",
    );
    table(
        &mut out,
        "rodr_controller",
        rodr_controller::ros_params::declared(),
        rodr_controller::ros_params::check_change,
    );
    table(
        &mut out,
        "arm_plant_sim",
        arm_plant_sim::ros_params::declared(),
        arm_plant_sim::ros_params::check_change,
    );
    out
}

#[test]
fn the_parameter_docs_are_the_codes() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/PARAMETERS.md");
    let want = generated();
    if std::env::var_os("RODR_BLESS").is_some() {
        std::fs::write(&path, &want).unwrap();
    }
    let have = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        have == want,
        "docs/PARAMETERS.md differs from the nodes' declared parameters; regenerate it with \
         RODR_BLESS=1 cargo test --release -p system_tests --test parameter_docs"
    );
}
