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
