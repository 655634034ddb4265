//! docs/PARAMETERS.md is generated from the nodes' parameter tables (`ros_params::table()`: each
//! parameter once, with default, unit, fixed or settable, meaning), the tables the nodes declare
//! their parameters from, check changes against and print `--help` from; so a parameter added to
//! the code and not to the docs fails here. `RODR_BLESS=1 cargo test --release -p system_tests
//! --test parameter_docs` writes the file anew.
#![allow(clippy::unwrap_used)]

use std::path::Path;

fn generated() -> String {
    let mut out = String::from(
        "# Parameters\n\nGenerated from the nodes' parameter tables (`ros_params::table()` of \
         `rodr_controller` and `arm_plant_sim`; a test fails when this file and the code \
         differ). Set them as ROS 2 parameters: `--ros-args -p NAME:=VALUE` or `--params-file \
         FILE` (examples in `launch_scripts/params/`); `use_sim_time` is ROS's own. A parameter \
         fixed after start is refused by `ros2 param set` while the node runs.\n",
    );
    out.push_str(&rodr_controller::ros_params::table().markdown("rodr_controller"));
    out.push_str(&arm_plant_sim::ros_params::table().markdown("arm_plant_sim"));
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
        "docs/PARAMETERS.md differs from the nodes' parameter tables; regenerate it with \
         RODR_BLESS=1 cargo test --release -p system_tests --test parameter_docs"
    );
}

#[test]
fn the_nodes_refuse_changes_of_exactly_the_fixed_parameters() {
    type Check = fn(
        &std::collections::BTreeMap<String, rodr_params::ParamValue>,
        &str,
        &rodr_params::ParamValue,
    )
        -> Result<std::collections::BTreeMap<String, rodr_params::ParamValue>, String>;
    let nodes: [(&rodr_params::ParamTable, Check); 2] = [
        (
            rodr_controller::ros_params::table(),
            rodr_controller::ros_params::check_change,
        ),
        (
            arm_plant_sim::ros_params::table(),
            arm_plant_sim::ros_params::check_change,
        ),
    ];
    for (table, check) in nodes {
        let defaults = table.declared().into_iter().collect();
        for s in table.specs() {
            // Setting a parameter to its default: refused only for the fixed ones.
            let refused = matches!(check(&defaults, &s.name, &s.default), Err(e) if e.contains("fixed after start"));
            assert_eq!(refused, s.fixed, "{}", s.name);
        }
    }
}
