#!/usr/bin/env bash
# The test command of the README: installs what the tests need, builds (with the network),
# then runs the whole suite inside a loopback-only network namespace (DDS never leaves the machine).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"
.ci/install_deps.sh
export RODR_PYTHON="$root/.venv/bin/python"
# What `cargo test` runs (libs, bins, tests); the benches are compiled by clippy in .ci/run and
# run by hand (README, "Measured performance").
cargo build --release --workspace --lib --bins --tests
RODR_DDS_TESTS=required RODR_SLURM_TESTS=required launch_scripts/netns.sh \
  cargo test --release --workspace --offline "$@"
