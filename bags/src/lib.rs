//! MCAP bags for rodr (DESIGN.md, "Parts and how data flows": `bags`), without the middleware:
//! no DDS in this crate's dependency tree (recording and playing over DDS are `rodr_bag`'s).
//!
//! - [`writer::BagWriter`]: writes a bare `.mcap` that `ros2 bag`, Foxglove and rosbags read;
//!   [`split::SplitWriter`]: a recording as one file or a rosbag2 directory split by size or time;
//! - [`reader::Bag`]: opens a `.mcap` or a rosbag2 directory, lists topics, iterates messages in
//!   log-time order, decodes them with `msgs`, and reads what survives of a damaged file;
//! - [`export`]: one CSV per topic; [`plot`]: the paper's figures 2-4 (from [`figures`]: the
//!   run streamed and thinned to the figures' pixels); [`info`]: the summary `rodr-bag info`
//!   prints;
//! - [`qos`]: the rosbag2 `offered_qos_profiles` YAML;
//! - [`params`]: the nodes' parameters stored in the bag, and the nodes' parameter mappings;
//! - [`report`]: the run summary of DESIGN.md from a recorded run; [`replay`]: the recorded
//!   joint states through a fresh controller, compared bit for bit with the recorded commands;
//!   [`recorded`]: what both read from a bag; [`stream`] and [`feed`]: the run read as a stream
//!   in log-time order, so `report`, `replay` and `plot` hold what their output needs, not the
//!   bag ([`summary`]: the run summary in one pass; the former in-memory report and replay, the
//!   reference the streaming ones are tested against, is a test oracle in `test_support`).

pub mod compare;
pub mod error;
pub mod export;
pub mod feed;
pub mod figures;
pub mod ground_truth;
pub mod info;
pub mod params;
pub mod plot;
pub mod qos;
pub mod reader;
pub mod recorded;
pub mod replay;
pub mod report;
pub mod run;
pub mod split;
pub mod stream;
pub mod summary;
pub mod writer;

pub use error::{BagError, Result};
pub use reader::{AnyMessage, Bag, BagMessage, ChannelInfo, MetadataRecord};
pub use writer::{BagWriter, ChannelId, Compression, WriterOptions};

/// Default topic names (DESIGN.md, "Topics").
pub mod topics {
    /// Joint states from the plant.
    pub const JOINT_STATES: &str = "/joint_states";
    /// Motor voltage commands from the controller.
    pub const MOTOR_VOLTAGES: &str = "/motor_voltages";
    /// The controller's q_d, q̇_d per sample.
    pub const REFERENCE: &str = "/rodr_controller/reference";
    /// Simulation time (lockstep).
    pub const CLOCK: &str = "/clock";
}
