#!/usr/bin/env python3
"""Runs the workspace's built test executables in two lanes at once, each executable in a
loopback-only network namespace of its own (launch_scripts/netns.sh), as `cargo test` would run
them one after the other: the same executables, working directory and libtest output.

  .ci/lanes.py ARTIFACTS_JSON

ARTIFACTS_JSON is what `cargo test --no-run --message-format=json` printed. The real-time lane
holds the tests whose processes keep wall-clock periods (a driver or a real-time pair driven)
and runs them under SCHED_FIFO 10 (`chrt`), inherited by every process they start, so the other
lane's load on the normal scheduler does not reach them (Python's fake driver missed its 1 kHz
period under it, 1,278 µs p50, when the lane ran unprioritised); what the tests give a priority of
its own (the check at 60, drivers and nodes at 50 or 40) keeps it. The other lane holds the rest
(lockstep, bags, security, the launch scripts, Slurm) and the doc-tests. The lanes are apart, and each executable has its own namespace, so no
DDS domain or port is shared between two executables that run at the same time. Last, with the
lanes done, the executables that no load beside them may touch run alone, one after the other
(ALONE). Each lane stops at its first failing executable, as cargo does; each lane's output is
printed whole when it ends.
Exit 0 when every executable passed, else 101 (cargo's code for failed tests).
"""

import json
import os
import subprocess
import sys
import tempfile
import threading

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
NETNS = os.path.join(ROOT, "launch_scripts", "netns.sh")

# system_tests' executables that run drivers, controllers or checks in real time, and the
# SCHED_FIFO priority of their lane (below every priority a test sets itself).
REAL_TIME_PRIORITY = "10"
REAL_TIME = {
    "e2e_driver_faults",
    "e2e_faults",
    "e2e_interop",
    "e2e_realtime_contract",
}
# system_tests' executables that no load beside them may touch, run alone after both lanes: a
# Python driver at 1 kHz (rclpy's kept a 1,095 µs period p50 beside the other lane, even at
# SCHED_FIFO: the two vCPUs share their caches), and the live view's best-effort readers (8
# clients got 101 of 300 joint states beside the real-time lane).
ALONE = {
    "e2e_driver_check",
    "e2e_rclpy",
    "e2e_view",
}


def executables(path):
    """(target, kind, source, executable, package directory) of each test executable."""
    out = []
    with open(path, encoding="utf-8") as f:
        for line in f:
            if not line.startswith("{"):
                continue
            m = json.loads(line)
            if m.get("reason") != "compiler-artifact" or not m.get("profile", {}).get("test"):
                continue
            if not m.get("executable"):
                continue
            t = m["target"]
            pkg_dir = os.path.dirname(m["manifest_path"])
            src = os.path.relpath(t["src_path"], pkg_dir)
            out.append((t["name"], t["kind"][0], src, m["executable"], pkg_dir))
    return out


def can_use_fifo():
    """Whether chrt can set SCHED_FIFO here (root, or CAP_SYS_NICE)."""
    return subprocess.call(["chrt", "-f", REAL_TIME_PRIORITY, "true"],
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL) == 0


def lane_of(package_dir, target):
    if os.path.basename(package_dir) == "system_tests":
        if target in REAL_TIME:
            return "real-time"
        if target in ALONE:
            return "alone"
    return "other"


def run_lane(name, commands, results):
    """Runs (header, argv, cwd) in order until one fails; its output into a temporary file."""
    log = tempfile.TemporaryFile(mode="w+", encoding="utf-8", errors="replace")
    ok = True
    for header, argv, cwd in commands:
        log.write(f"     {header}\n")
        log.flush()
        code = subprocess.call(argv, cwd=cwd, stdout=log, stderr=subprocess.STDOUT)
        if code != 0:
            log.write(f"\nlane {name}: {header} failed (exit {code})\n")
            ok = False
            break
    log.seek(0)
    results[name] = (ok, log)


def main(argv):
    if len(argv) != 2:
        sys.stderr.write(__doc__)
        return 2
    lanes = {"real-time": [], "other": [], "alone": []}
    for target, kind, src, exe, pkg_dir in executables(argv[1]):
        rel = os.path.relpath(exe, ROOT)
        what = f"unittests {src}" if kind in ("lib", "bin") else src
        lane = lane_of(pkg_dir, target)
        argv = [NETNS, exe]
        if lane == "real-time" and can_use_fifo():
            argv = ["chrt", "-f", REAL_TIME_PRIORITY] + argv
        lanes[lane].append((f"Running {what} ({rel})", argv, pkg_dir))
    # The doc-tests (compiled by rustdoc now, as cargo test does after the executables).
    lanes["other"].append(("Doc-tests (cargo test --doc)",
                           [NETNS, "cargo", "test", "--release", "--workspace", "--offline", "--doc"],
                           ROOT))
    results = {}
    together = ["real-time", "other"]
    threads = [threading.Thread(target=run_lane, args=(n, lanes[n], results)) for n in together]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    run_lane("alone", lanes["alone"], results)
    failed = []
    for name in lanes:
        ok, log = results[name]
        print(f"==== lane {name}: {len(lanes[name])} executables", flush=True)
        for line in log:
            sys.stdout.write(line)
        sys.stdout.flush()
        if not ok:
            failed.append(name)
    if failed:
        print(f"failed lane(s): {', '.join(failed)}", flush=True)
        return 101
    print("all lanes passed", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
