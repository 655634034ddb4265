#!/usr/bin/env bash
# The test command of the README: installs what the tests need, builds (with the network),
# then runs the whole suite, every test executable inside a loopback-only network namespace of
# its own (DDS never leaves the machine).
#
#   .ci/test.sh                 the whole suite, in two lanes at once (.ci/lanes.py)
#   .ci/test.sh ARGS...         `cargo test --release --workspace --offline ARGS...` in one
#                               namespace instead (e.g. a filter), one executable at a time
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"
.ci/install_deps.sh
export RODR_PYTHON="$root/.venv/bin/python"
export RODR_DDS_TESTS=required RODR_SLURM_TESTS=required
# What `cargo test` runs (libs, bins, tests); the benches are compiled by clippy in .ci/run and
# run by hand (README, "Measured performance").
cargo build --release --workspace --lib --bins --tests
if [ $# -gt 0 ]; then
  exec launch_scripts/netns.sh cargo test --release --workspace --offline "$@"
fi
artifacts="$root/target/release/test-executables.json"
cargo test --release --workspace --offline --no-run --message-format=json >"$artifacts"
exec python3 .ci/lanes.py "$artifacts"
