#!/usr/bin/env python3
"""A stand-in for a real arm's hardware driver, for real-time-mode interop tests.

Publishes /joint_states (sensor_msgs/JointState; DDS rt/joint_states; reliable, volatile, keep
last 10) at --rate on absolute time.monotonic() deadlines, from its own model of two decoupled
geared DC motors driving constant inertias, and subscribes /motor_voltages
(std_msgs/Float64MultiArray). Each command takes effect from the moment it is taken from the
reader (to within one model step), through the driver's own limiter (non-finite -> 0 V, clip to
+-limit) and watchdog (0 V once no command has come for --command-timeout). At the end it prints
a summary (one JSON line with --json) and exits 0. See README.md for the summary's fields.

Model, per joint i (DESIGN.md plant values, q = r*theta_m, gravity and coupling left out):
    J_i q'' = (K_m / r) I - b q',     L I' = v - R I - (K_b / r) q'
    J_i = D_ii(q = [0, pi/2]) + J_m / r^2,   b = B_m / r^2
integrated with the exact zero-order-hold discretisation of a fixed step (--step, 50 us).
"""

import argparse
import json
import math
import os
import signal
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import ddsutil  # noqa: E402
import ros_types as rt  # noqa: E402
from cyclonedds.core import InstanceState, ReadCondition, SampleState, ViewState, WaitSet  # noqa: E402
from cyclonedds.pub import DataWriter  # noqa: E402
from cyclonedds.sub import DataReader  # noqa: E402
from cyclonedds.topic import Topic  # noqa: E402

# ----------------------------------------------------------------------------- the model

from motor_model import Plant  # noqa: E402

# ----------------------------------------------------------------------------- the driver

INJECT_EVERY = 100
INJECT_OFFSET_RAD = 0.5
BACKWARDS_NS = 5_000_000
FREEZE_SAMPLES = 40  # --inject freeze: a stuck driver repeats its last message this many times


def parse_args(argv):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--duration", type=float, required=True, help="seconds to publish")
    p.add_argument("--rate", type=float, default=1000.0, help="joint-state rate, Hz (default 1000)")
    p.add_argument("--joint-names", default="joint1,joint2", help="two comma-separated names")
    p.add_argument("--voltage-limit", type=float, default=40.0, help="limiter, V (default 40)")
    p.add_argument("--command-timeout", type=float, default=0.1, help="watchdog, s (default 0.1)")
    p.add_argument("--stamp", choices=["ros", "zero"], default="ros",
                   help="header.stamp: ros = system clock (CLOCK_REALTIME) at the sample; zero = 0")
    p.add_argument("--inject", choices=["none", "nan", "wrong-names", "wrong-count", "backwards", "freeze"],
                   default="none", help=f"after every {INJECT_EVERY}th sample, also send a bad one "
                   f"(freeze: then repeat the last message, same stamp, for {FREEZE_SAMPLES} samples)")
    p.add_argument("--fault", choices=["none", "other-clock", "deg-per-s", "sign-flip", "other-velocity"],
                   default="none",
                   help="a driver bug on every sample: other-clock = stamps from CLOCK_MONOTONIC (time since "
                   "boot) instead of the system clock; deg-per-s = velocity in degrees per second; "
                   "sign-flip = velocity negated; other-velocity = each joint reports the other's velocity")
    p.add_argument("--reliability", choices=["reliable", "best_effort"], default="reliable",
                   help="the joint_states writer's reliability (default reliable)")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON line")
    p.add_argument("--log-commands", metavar="FILE", help="write 't,v1,v2' per received command")
    p.add_argument("--wait-subscriber", type=float, default=10.0, metavar="S",
                   help="wait up to S s for a matched joint_states reader before sample 0 (default 10)")
    p.add_argument("--initial-q", default="0,1.5707963267948966", help="q(0), rad (default 0,pi/2)")
    p.add_argument("--step", type=float, default=5e-5, help="model step, s (default 5e-5)")
    a = p.parse_args(argv)
    a.names = [n.strip() for n in a.joint_names.split(",")]
    if len(a.names) != 2 or any(not n for n in a.names):
        p.error("--joint-names takes two names (the model has two motors)")
    try:
        a.q0 = [float(x) for x in a.initial_q.split(",")]
    except ValueError:
        p.error("--initial-q takes two numbers")
    if len(a.q0) != 2 or not all(math.isfinite(x) for x in a.q0):
        p.error("--initial-q takes two finite numbers")
    for name in ("duration", "rate", "voltage_limit", "command_timeout", "step"):
        v = getattr(a, name)
        if not (math.isfinite(v) and v > 0):
            p.error(f"--{name.replace('_', '-')} must be > 0")
    if not a.wait_subscriber >= 0:
        p.error("--wait-subscriber must be >= 0")
    if a.inject == "backwards" and a.stamp == "zero":
        p.error("--inject backwards needs --stamp ros")
    return a


def with_fault(fault: str, dq):
    """The velocity as a driver with `fault` reports it."""
    if fault == "deg-per-s":
        return [math.degrees(x) for x in dq]
    if fault == "sign-flip":
        return [-x for x in dq]
    if fault == "other-velocity":
        return [dq[1], dq[0]]
    return list(dq)


def stamp_of(ns: int) -> rt.Time:
    return rt.Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def main(argv=None) -> int:
    a = parse_args(argv)
    stop = {"flag": False}

    def on_signal(_sig, _frame):
        stop["flag"] = True

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)

    log_file = None
    if a.log_commands:
        try:
            log_file = open(a.log_commands, "w", encoding="utf-8")
        except OSError as e:
            ddsutil.die(f"fake_driver: cannot write {a.log_commands}: {e}", 2)

    try:
        dp = ddsutil.participant()
    except ddsutil.UsageError as e:
        ddsutil.die(f"fake_driver: {e}", 2)
    state_writer = DataWriter(dp, Topic(dp, "rt/joint_states", rt.JointState),
                              qos=ddsutil.qos(reliability=a.reliability))
    cmd_reader = DataReader(dp, Topic(dp, "rt/motor_voltages", rt.Float64MultiArray), qos=ddsutil.qos())
    ws = WaitSet(dp)
    ws.attach(ReadCondition(cmd_reader, SampleState.Any | ViewState.Any | InstanceState.Any))

    matched = ddsutil.wait_until(
        lambda: stop["flag"] or ddsutil.writer_matched(state_writer) > 0, a.wait_subscriber
    )
    if not matched or ddsutil.writer_matched(state_writer) == 0:
        print(f"fake_driver: no joint_states subscriber matched within {a.wait_subscriber} s; "
              "publishing anyway", file=sys.stderr, flush=True)

    period = 1.0 / a.rate
    limit = a.voltage_limit
    t0 = time.monotonic()
    t_end = t0 + a.duration
    plant = Plant(a.step, a.q0, t0)

    v_applied = [0.0, 0.0]  # after the limiter
    last_cmd_t = None  # arrival of the last applied command
    tripped = False  # watchdog state (only after a first command)
    st = {
        "samples_sent": 0, "commands_received": 0, "bad_commands": 0, "over_limit": 0,
        "any_non_finite": False, "watchdog_zero_samples": 0, "watchdog_trips": 0,
        "injected_sent": 0, "samples_before_first_command": 0, "missed_deadlines": 0,
    }
    max_abs = [0.0, 0.0]
    first_cmd_t = None
    last_any_cmd_t = None
    max_gap = 0.0
    prev_stamp_ns = None
    frozen = {"left": 0, "msg": None}

    def effective_v(t: float):
        return [0.0, 0.0] if (last_cmd_t is None or tripped) else v_applied

    def advance(t: float):
        """Moves the model to time t, tripping the watchdog on the way if due."""
        nonlocal tripped
        if last_cmd_t is not None and not tripped:
            wd = last_cmd_t + a.command_timeout
            if wd <= t:
                plant.advance_to(wd, v_applied)
                tripped = True
                st["watchdog_trips"] += 1
        plant.advance_to(t, effective_v(t))

    def on_command(msg, t: float):
        nonlocal last_cmd_t, tripped, first_cmd_t, last_any_cmd_t, max_gap
        st["commands_received"] += 1
        if first_cmd_t is None:
            first_cmd_t = t
        if last_any_cmd_t is not None:
            max_gap = max(max_gap, t - last_any_cmd_t)
        last_any_cmd_t = t
        data = list(msg.data)
        if log_file is not None:
            log_file.write(",".join([f"{t - t0:.6f}"] + [repr(float(x)) for x in data]) + "\n")
        if len(data) != 2:
            st["bad_commands"] += 1
            return
        advance(t)  # the old voltage acts until now
        out = []
        over = False
        for i, x in enumerate(data):
            if not math.isfinite(x):
                st["any_non_finite"] = True
                if math.isinf(x):
                    over = True
                out.append(0.0)
                continue
            max_abs[i] = max(max_abs[i], abs(x))
            if abs(x) > limit:
                over = True
            out.append(min(limit, max(-limit, x)))
        if over:
            st["over_limit"] += 1
        v_applied[:] = out
        last_cmd_t = t
        tripped = False

    def publish(msg):
        state_writer.write(msg)

    def send_sample(now: float):
        nonlocal prev_stamp_ns
        advance(now)
        if frozen["left"] > 0:  # a stuck driver: the arm moves on, the message does not
            frozen["left"] -= 1
            publish(frozen["msg"])
            st["samples_sent"] += 1
            st["injected_sent"] += 1
            return
        q, dq = plant.q(), with_fault(a.fault, plant.dq())
        ns = (time.monotonic_ns() if a.fault == "other-clock" else time.time_ns()) if a.stamp == "ros" else 0
        msg = rt.JointState(header=rt.Header(stamp=stamp_of(ns), frame_id=""),
                            name=list(a.names), position=q, velocity=dq, effort=[])
        publish(msg)
        st["samples_sent"] += 1
        if first_cmd_t is None:
            st["samples_before_first_command"] += 1
        elif tripped:
            st["watchdog_zero_samples"] += 1
        if a.inject == "freeze" and st["samples_sent"] % INJECT_EVERY == 0:
            frozen["left"], frozen["msg"] = FREEZE_SAMPLES, msg
        elif a.inject != "none" and st["samples_sent"] % INJECT_EVERY == 0:
            bad_q = [x + INJECT_OFFSET_RAD for x in q]
            bad_ns = max(time.time_ns(), ns + 1) if a.stamp == "ros" else 0  # newer than the good one
            bad = rt.JointState(header=rt.Header(stamp=stamp_of(bad_ns)), name=list(a.names),
                                position=bad_q, velocity=list(dq), effort=[])
            if a.inject == "nan":
                bad.position[0] = math.nan
                bad.velocity[1] = math.nan
            elif a.inject == "wrong-names":
                bad.name = ["wrong_" + n for n in a.names]
            elif a.inject == "wrong-count":
                bad.position = bad.position[:1]
                bad.velocity = bad.velocity[:1]
            elif a.inject == "backwards":
                bad.header.stamp = stamp_of(max(0, (prev_stamp_ns or ns) - BACKWARDS_NS))
            publish(bad)
            st["injected_sent"] += 1
        prev_stamp_ns = ns

    deadline_index = 0
    next_deadline = t0
    while not stop["flag"]:
        now = time.monotonic()
        if now >= t_end:
            break
        if now >= next_deadline:
            send_sample(now)
            deadline_index += 1
            next_deadline = t0 + deadline_index * period
            if next_deadline <= now:  # late by more than a period: skip, do not burst
                missed = int((now - next_deadline) / period) + 1
                st["missed_deadlines"] += missed
                deadline_index += missed
                next_deadline = t0 + deadline_index * period
            continue
        wake = min(next_deadline, t_end)
        if last_cmd_t is not None and not tripped:
            wake = min(wake, last_cmd_t + a.command_timeout)
        ws.wait(max(0, int((wake - now) * 1e9)))
        try:
            cmds = cmd_reader.take(N=64)
        except Exception as e:  # undecodable sample
            print(f"fake_driver: cannot decode a command: {e}", file=sys.stderr, flush=True)
            continue
        if cmds:
            t_arr = time.monotonic()
            for c in cmds:
                if c.sample_info.valid_data:
                    on_command(c, t_arr)
        else:
            advance(time.monotonic())  # keeps the watchdog's trip time exact

    advance(time.monotonic())
    if log_file is not None:
        log_file.close()
    n = st["commands_received"]
    rate = None
    if n >= 2 and last_any_cmd_t > first_cmd_t:
        rate = (n - 1) / (last_any_cmd_t - first_cmd_t)
    summary = {
        "samples_sent": st["samples_sent"],
        "commands_received": n,
        "max_abs_voltage_v": max_abs,
        "any_non_finite": st["any_non_finite"],
        "over_limit": st["over_limit"],
        "watchdog_zero_samples": st["watchdog_zero_samples"],
        "first_command_after_s": None if first_cmd_t is None else first_cmd_t - t0,
        "final_q": plant.q(),
        "command_rate_hz": rate,
        "final_dq": plant.dq(),
        "bad_commands": st["bad_commands"],
        "watchdog_trips": st["watchdog_trips"],
        "samples_before_first_command": st["samples_before_first_command"],
        "injected_sent": st["injected_sent"],
        "inject": a.inject,
        "missed_deadlines": st["missed_deadlines"],
        "max_command_gap_s": max_gap if n >= 2 else None,
        "duration_s": time.monotonic() - t0,
        "rate_hz": a.rate,
        "joint_names": a.names,
        "subscriber_matched": ddsutil.writer_matched(state_writer) > 0,
    }
    if a.json:
        print(json.dumps(ddsutil.to_jsonable(summary), allow_nan=False), flush=True)
    else:
        for k, v in summary.items():
            print(f"{k}: {v}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
