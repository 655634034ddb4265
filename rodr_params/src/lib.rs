//! ROS 2 parameters as rodr's nodes and tools read them, without the middleware: the value
//! ([`ParamValue`]) and its YAML mapping, a node's parameter map and typed getters ([`map`]), a
//! node's parameter table ([`table`]: the one place each parameter is spelled), and the groups
//! more than one node declares ([`realtime`], [`input_qos`]). The
//! nodes' own tables (`rodr_controller::ros_params`, `arm_plant_sim::ros_params`) build on it, so
//! `rodr-bag` reads a bag's parameters with the nodes' rules and links no DDS for it.

pub mod input_qos;
pub mod map;
pub mod realtime;
pub mod table;
pub mod value;

pub use map::ParamMap;
pub use table::{ParamSpec, ParamTable};
pub use value::ParamValue;

/// The parameter groups every node declares, after its own: `realtime.*`, then `qos.*`.
pub fn shared_groups() -> ParamTable {
    realtime::table().extend(input_qos::table())
}

/// Checks the parameter groups every node declares (`realtime.*`, `qos.*`) in a node's set.
pub fn check_shared_groups(m: &ParamMap) -> Result<(), String> {
    for (name, _) in realtime::declared() {
        if let Some(Err(e)) = realtime::check(&name, map::get(m, &name)?) {
            return Err(format!("`{name}`: {e}"));
        }
    }
    input_qos::from_params(m)?;
    Ok(())
}
