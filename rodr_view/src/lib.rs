//! `rodr-view`: a Foxglove WebSocket view of a running rodr pair, or of a recorded bag with
//! playback control, without a ROS install. A process of its own (the only one of the workspace
//! that links the Foxglove SDK and its tokio runtime), never in a control loop.
//!
//! - [`live`]: joins the domain as the recorder does and serves the run's topics as `cdr`
//!   channels with their `ros2msg` schemas, plus the derived end-point error ([`derived`]) and
//!   the view's own counts; the controller's parameters are the viewer's parameter panel
//!   ([`params`], [`param_client`]), set through the controller's own validation.
//! - [`playback`]: a bag (a file or a split directory), with play, pause, seek and speed, in
//!   the memory of one chunk.
//! - [`outlet`] and [`rate`]: the channels and their per-channel rate limits.

pub mod derived;
pub mod error;
pub mod live;
pub mod outlet;
pub mod param_client;
pub mod params;
pub mod playback;
pub mod rate;
pub mod reorder;
pub mod run_msg;
pub mod server;

pub use error::ViewError;
