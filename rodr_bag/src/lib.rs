//! `rodr-bag`'s DDS half, on the bag library [`bags`] and the ROS 2 glue `rodr_ros`:
//!
//! - [`record`]: topics recorded as received, with the nodes' parameters, into one MCAP file or a
//!   split rosbag2 directory;
//! - [`play`]: a bag played back over DDS with its recorded timing;
//! - [`dds`]: the topic table and the QoS to republish with; [`qos`]: a publisher's QoS as the
//!   bag records it.
//!
//! The offline subcommands (info, export, plot, report, replay, compare) are [`bags`]'s, which
//! links no DDS.

pub mod dds;
pub mod error;
pub mod play;
pub mod qos;
pub mod record;

pub use error::{Result, RodrBagError};
