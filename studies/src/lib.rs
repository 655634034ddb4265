//! Parameter studies of the offline closed loop (`closed_loop::offline`): a YAML study file
//! sets axes (controller, scenario, seed, σ, inductance, payload, nominal-model scale,
//! disturbance, actuation delay, duration); the grid (Cartesian product) or a Monte-Carlo set of
//! runs is checked, run in parallel with rayon (order kept: the rows are the same bit for bit
//! whatever the thread count), and written as rows.csv / rows.jsonl, a summary table and PNG plots.
//! [`shard`]: a slice of the rows per task of a batch scheduler's array job, merged back into
//! the outputs of a single run.

pub mod axis;
pub mod axis_parse;
pub mod cli;
pub mod grid;
pub mod output;
pub mod payload;
pub mod plots;
pub mod run;
pub mod shard;
pub mod study_file;
pub mod table;
