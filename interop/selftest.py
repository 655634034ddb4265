#!/usr/bin/env python3
"""Runs echo.py, pub.py and fake_driver.py against each other and checks their outputs.
Must run inside a loopback-only network namespace (use selftest.sh). Exit 0 if all checks pass."""

import json
import math
import os
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
PY = sys.executable
failures = []


def script(name, *args):
    return [PY, os.path.join(HERE, name), *map(str, args)]


def check(cond, what):
    print(("ok   " if cond else "FAIL ") + what, flush=True)
    if not cond:
        failures.append(what)


def lines(text):
    return [json.loads(x) for x in text.splitlines() if x.strip()]


def main():
    env = dict(os.environ, ROS_DOMAIN_ID=os.environ.get("ROS_DOMAIN_ID", "77"))
    tmp = tempfile.mkdtemp(prefix="interop_selftest_")

    # 1. pub -> echo, Float64MultiArray, incl. a non-finite value
    echo = subprocess.Popen(script("echo.py", "--topic", "/motor_voltages", "--type",
                                   "std_msgs/msg/Float64MultiArray", "--count", 20, "--timeout", 10,
                                   "--wait-publisher", 10), stdout=subprocess.PIPE, text=True, env=env)
    pub = subprocess.run(script("pub.py", "--topic", "/motor_voltages", "--type", "std_msgs/msg/Float64MultiArray",
                                "--msg", '{"layout": {"dim": [{"label": "motor", "size": 2, "stride": 2}]},'
                                ' "data": [1.5, "NaN"]}', "--count", 20, "--rate", 200), env=env)
    out, _ = echo.communicate(timeout=30)
    msgs = lines(out)
    check(pub.returncode == 0 and echo.returncode == 0, "pub/echo exit 0")
    check(len(msgs) == 20 and all(m["data"] == [1.5, "NaN"] for m in msgs), "20 messages, data [1.5, NaN]")
    check(all(m["layout"]["dim"] == [{"label": "motor", "size": 2, "stride": 2}] for m in msgs), "layout kept")
    check(all(isinstance(m["_recv_time"], float) for m in msgs), "_recv_time present")

    # 2. no publisher / timeout -> exit 1
    r = subprocess.run(script("echo.py", "--topic", "/nothing", "--type", "rosgraph_msgs/msg/Clock",
                              "--count", 1, "--wait-publisher", 0.5), capture_output=True, text=True, env=env)
    check(r.returncode == 1 and "no publisher" in r.stderr, "echo --wait-publisher without publisher: exit 1")
    r = subprocess.run(script("echo.py", "--topic", "/nothing", "--type", "rosgraph_msgs/msg/Clock",
                              "--count", 1, "--timeout", 0.5), capture_output=True, text=True, env=env)
    check(r.returncode == 1 and "timeout" in r.stderr, "echo --timeout without messages: exit 1")
    r = subprocess.run(script("param_client.py", "--node", "/nobody", "--timeout", 1, "list"),
                       capture_output=True, text=True, env=env)
    check(r.returncode == 1 and "no service" in r.stderr, "param_client without service: exit 1")

    # 3. fake_driver: commands, limiter, watchdog, log
    log = os.path.join(tmp, "cmds.csv")
    drv = subprocess.Popen(script("fake_driver.py", "--duration", 2.5, "--json", "--log-commands", log,
                                  "--command-timeout", 0.1), stdout=subprocess.PIPE, text=True, env=env)
    echo = subprocess.Popen(script("echo.py", "--topic", "/joint_states", "--type", "sensor_msgs/msg/JointState",
                                   "--count", 1500, "--timeout", 10, "--wait-publisher", 10),
                            stdout=subprocess.PIPE, text=True, env=env)
    pub = subprocess.run(script("pub.py", "--topic", "/motor_voltages", "--type", "std_msgs/msg/Float64MultiArray",
                                "--msg", '{"data": [10.0, -50.0]}', "--count", 200, "--rate", 400), env=env)
    out, _ = echo.communicate(timeout=30)
    dout, _ = drv.communicate(timeout=30)
    states = lines(out)
    s = json.loads(dout)
    check(pub.returncode == 0 and drv.returncode == 0 and echo.returncode == 0, "driver/echo/pub exit 0")
    check(s["commands_received"] == 200, f"200 commands received ({s['commands_received']})")
    check(s["max_abs_voltage_v"] == [10.0, 50.0] and s["over_limit"] == 200, "max |v| [10, 50], 200 over limit")
    check(s["watchdog_trips"] == 1 and s["watchdog_zero_samples"] > 500, "watchdog fired once after the commands")
    check(not s["any_non_finite"] and s["bad_commands"] == 0, "no bad commands")
    check(300 <= s["command_rate_hz"] <= 500, f"command rate ~400 Hz ({s['command_rate_hz']:.0f})")
    check(s["final_q"][0] > 0 and s["final_q"][1] < math.pi / 2, f"joints moved with the voltage signs ({s['final_q']})")
    check(2000 <= s["samples_sent"] <= 2501, f"~2500 samples at 1 kHz ({s['samples_sent']})")
    check(len(states) == 1500 and all(m["name"] == ["joint1", "joint2"] and m["effort"] == [] for m in states),
          "1500 joint states with names, effort []")
    stamps = [m["header"]["stamp"]["sec"] + 1e-9 * m["header"]["stamp"]["nanosec"] for m in states]
    check(all(b > a for a, b in zip(stamps, stamps[1:])), "stamps increase")
    check(stamps[0] > 1e9, "stamps are ROS (system clock) time")
    with open(log) as f:
        rows = [r.strip().split(",") for r in f if r.strip()]
    check(len(rows) == 200 and all(r[1:] == ["10.0", "-50.0"] for r in rows), "command log: 200 rows t,v1,v2")

    # 4. inject: the bad samples, every 100th
    drv = subprocess.Popen(script("fake_driver.py", "--duration", 1.0, "--rate", 500, "--inject", "wrong-names",
                                  "--json"), stdout=subprocess.PIPE, text=True, env=env)
    echo = subprocess.Popen(script("echo.py", "--topic", "/joint_states", "--type", "sensor_msgs/msg/JointState",
                                   "--count", 302, "--timeout", 10, "--wait-publisher", 10),
                            stdout=subprocess.PIPE, text=True, env=env)
    out, _ = echo.communicate(timeout=30)
    dout, _ = drv.communicate(timeout=30)
    states = lines(out)
    bad = [i for i, m in enumerate(states) if m["name"] != ["joint1", "joint2"]]
    check(bad == [100, 201], f"wrong-names after samples 100, 200 ({bad})")
    s = json.loads(dout)
    check(s["injected_sent"] >= 4, f"injected_sent ({s['injected_sent']})")

    print("selftest:", "FAILED: " + "; ".join(failures) if failures else "all checks passed", flush=True)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
