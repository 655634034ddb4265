#!/usr/bin/env bash
# Kept for the tests and notes that name it: see launch_scripts/netns.sh.
exec "$(dirname "$0")/../launch_scripts/netns.sh" "$@"
