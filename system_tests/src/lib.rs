//! Process-level tests of the workspace (`tests/`): the node binaries, `rodr-bag`, `rodr-offline`
//! and the launch scripts as separate processes, over DDS inside a loopback-only network
//! namespace (`launch_scripts/netns.sh`), and against the interop peers of `interop/`. The
//! binaries are built first (`cargo build --release --workspace --bins`); the helpers are the
//! workspace's `test_support`. This library is empty.
