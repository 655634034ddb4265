//! Process helpers for the DDS tests: the workspace binaries and the Python interop peer as
//! child processes with a ROS domain of each test's own, inside the loopback-only network
//! namespace. The shared part is the workspace's `test_support`.
#![allow(dead_code, clippy::unwrap_used)]

use std::path::PathBuf;

pub use test_support::*;

/// `rodr-bag` as built for this test.
pub fn rodr_bag() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_rodr-bag"))
}

/// A fresh scratch directory for one test.
pub fn scratch(test: &str) -> PathBuf {
    scratch_dir("rodr-bags", test)
}
