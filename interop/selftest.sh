#!/usr/bin/env bash
# Runs interop/selftest.py (echo, pub, fake_driver against each other) inside a loopback-only
# network namespace. Usage: bash interop/selftest.sh   (from anywhere; needs .venv, see README.md)
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
py="${RODR_PYTHON:-$root/.venv/bin/python}"
exec "$root/.ci/netns.sh" "$py" "$root/interop/selftest.py"
