#!/usr/bin/env python3
"""Real ROS 2 against rodr: ROS 2 Jazzy rclpy with its default RMW (rmw_fastrtps_cpp, Fast DDS 2.14),
installed from pip into .venv by .ci/setup_venv.sh. What `ros2 topic echo`, `ros2 param` and a
ROS 2 driver or simulator do, in a few lines of rclpy each (ros2cli itself is not on pip).

  echo TOPIC TYPE [--count N]      a default-QoS subscription (reliable, volatile, keep last 10, as
       [--depth D]                 `ros2 topic echo`); one JSON line per message; exits 0 after N.
                                   --depth deepens only the local queue (what matches is the same:
                                   reliable, volatile), so a slow Python loses nothing
  params NODE                      AsyncParameterClient: list, get, describe, set (one accepted, one
                                   refused) while /parameter_events is watched; one JSON object
  plant --states CSV               lockstep with /clock, as a simulator: sample k publishes /clock and
                                   /joint_states stamped t_k = k*sigma (q, qdot from the CSV that
                                   `rodr-offline --csv` writes) and waits for the answer;
                                   one line `k,v1,v2` per answer (shortest round-trip floats)
  driver --duration S              real time, as a hardware driver: /joint_states at --rate stamped
                                   with the ROS clock from motor_model.Plant driven by the newest
                                   /motor_voltages; one JSON summary; --qos sensor_data publishes
                                   best effort (SensorDataQoS) as many drivers do; --wait-for
                                   reader starts without a command writer (for a tool that
                                   listens first); --command-timeout S adds a watchdog;
                                   SIGINT or SIGTERM ends it early, the summary still printed

Every mode waits for discovery (matched endpoints) before it starts and exits 1 with a message
on a timeout. Exit 2: bad arguments. Run it inside the loopback network namespace like every DDS
test (ROS_DOMAIN_ID chooses the domain).
"""

import argparse
import json
import math
import os
import signal
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import rclpy  # noqa: E402
from builtin_interfaces.msg import Time  # noqa: E402
from rclpy.parameter import Parameter, parameter_value_to_python  # noqa: E402
from rclpy.qos import qos_profile_parameter_events, qos_profile_sensor_data  # noqa: E402
from rclpy.signals import SignalHandlerOptions  # noqa: E402
from rcl_interfaces.msg import ParameterEvent  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Float64MultiArray, Header  # noqa: E402

TYPES = {
    "std_msgs/msg/Float64MultiArray": Float64MultiArray,
    "sensor_msgs/msg/JointState": JointState,
    "rosgraph_msgs/msg/Clock": Clock,
    "rcl_interfaces/msg/ParameterEvent": ParameterEvent,
}


def die(msg: str, code: int = 1):
    print(f"rclpy_peer: {msg}", file=sys.stderr, flush=True)
    sys.exit(code)


def spin_until(node, cond, timeout_s: float, step_s: float = 0.01) -> bool:
    end = time.monotonic() + timeout_s
    while not cond():
        if time.monotonic() > end:
            return False
        rclpy.spin_once(node, timeout_sec=step_s)
    return True


def stamp_of(ns: int) -> Time:
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def ns_of(t) -> int:
    return t.sec * 1_000_000_000 + t.nanosec


def to_json(msg):
    if isinstance(msg, Float64MultiArray):
        return {
            "layout": {"dim": [{"label": d.label, "size": d.size, "stride": d.stride}
                               for d in msg.layout.dim], "data_offset": msg.layout.data_offset},
            "data": list(msg.data),
        }
    if isinstance(msg, JointState):
        return {"stamp_ns": ns_of(msg.header.stamp), "frame_id": msg.header.frame_id,
                "name": list(msg.name), "position": list(msg.position),
                "velocity": list(msg.velocity), "effort": list(msg.effort)}
    if isinstance(msg, Clock):
        return {"clock_ns": ns_of(msg.clock)}
    if isinstance(msg, ParameterEvent):
        return {"node": msg.node, "changed": [p.name for p in msg.changed_parameters],
                "new": [p.name for p in msg.new_parameters]}
    return {"repr": repr(msg)}


# ----------------------------------------------------------------------------------- echo

def echo(node, a) -> int:
    cls = TYPES.get(a.type)
    if cls is None:
        die(f"unknown type {a.type} (known: {', '.join(sorted(TYPES))})", 2)
    got = []

    def on_msg(m):
        got.append(m)
        print(json.dumps(to_json(m)), flush=True)

    node.create_subscription(cls, a.topic, on_msg, a.depth)
    if not spin_until(node, lambda: node.count_publishers(a.topic) > 0, a.timeout):
        die(f"no publisher of {a.topic} within {a.timeout} s")
    print(json.dumps({"matched": a.topic}), file=sys.stderr, flush=True)
    if not spin_until(node, lambda: a.count and len(got) >= a.count, a.timeout):
        if a.count:
            die(f"{len(got)} of {a.count} messages on {a.topic} within {a.timeout} s")
    return 0


# --------------------------------------------------------------------------------- params

def value_of(pv):
    """rcl_interfaces/ParameterValue -> a JSON value."""
    v = parameter_value_to_python(pv)
    return list(v) if not isinstance(v, (str, bytes, bool, int, float, type(None))) else v


def params(node, a) -> int:
    from rclpy.parameter_client import AsyncParameterClient

    events = []
    node.create_subscription(ParameterEvent, "/parameter_events", events.append,
                             qos_profile_parameter_events)
    client = AsyncParameterClient(node, a.node)
    if not client.wait_for_services(timeout_sec=a.timeout):
        die(f"the parameter services of {a.node} did not appear within {a.timeout} s")
    if not spin_until(node, lambda: node.count_publishers("/parameter_events") > 0, a.timeout):
        die(f"no /parameter_events publisher within {a.timeout} s")

    def call(future, what):
        rclpy.spin_until_future_complete(node, future, timeout_sec=a.timeout)
        if not future.done() or future.result() is None:
            die(f"{what}: no answer within {a.timeout} s")
        return future.result()

    out = {}
    out["names"] = list(call(client.list_parameters(), "list_parameters").result.names)
    got = call(client.get_parameters(["sigma_s", a.name]), "get_parameters")
    out["get"] = [value_of(v) for v in got.values]
    d = call(client.describe_parameters([a.name]), "describe_parameters")
    out["describe"] = [{"name": x.name, "type": x.type, "read_only": x.read_only,
                        "description": x.description} for x in d.descriptors]
    good = json.loads(a.value)
    bad = json.loads(a.refused)
    results = []
    for v in (good, bad):
        r = call(client.set_parameters([Parameter(a.name, value=v)]), "set_parameters")
        results.append({"successful": r.results[0].successful, "reason": r.results[0].reason})
    out["set"] = results
    out["after"] = [value_of(v) for v in call(client.get_parameters([a.name]), "get").values]
    spin_until(node, lambda: any(a.name in [p.name for p in e.changed_parameters] for e in events),
               10.0)
    fqn = a.node if a.node.startswith("/") else "/" + a.node
    out["events"] = [to_json(e) for e in events if e.node == fqn]
    print(json.dumps(out), flush=True)
    return 0


# ---------------------------------------------------------------------------------- plant

def read_states(path: str, samples: int):
    rows = []
    with open(path, encoding="utf-8") as f:
        header = f.readline().strip().split(",")
        col = {n: i for i, n in enumerate(header)}
        for line in f:
            x = line.strip().split(",")
            rows.append(([float(x[col["q1_rad"]]), float(x[col["q2_rad"]])],
                         [float(x[col["qdot1_radps"]]), float(x[col["qdot2_radps"]])]))
            if len(rows) >= samples:
                break
    return rows


def plant(node, a) -> int:
    rows = read_states(a.states, a.samples)
    answers = []
    refs = set()
    node.create_subscription(Float64MultiArray, "/motor_voltages", answers.append, 10)
    node.create_subscription(JointState, "/rodr_controller/reference",
                             lambda m: refs.add(ns_of(m.header.stamp)), 10)
    clock = node.create_publisher(Clock, "/clock", 1)
    states = node.create_publisher(JointState, "/joint_states", 10)
    # The controller takes its time from the states' stamps; /clock is for the other nodes.
    ready = lambda: (states.get_subscription_count() > 0  # noqa: E731
                     and node.count_publishers("/motor_voltages") > 0)
    if not spin_until(node, ready, a.timeout):
        die(f"the controller did not appear within {a.timeout} s (joint_states readers "
            f"{states.get_subscription_count()}, motor_voltages writers "
            f"{node.count_publishers('/motor_voltages')})")
    sigma_ns = round(a.sigma * 1e9)
    t0 = time.monotonic()
    for k, (q, dq) in enumerate(rows):
        ns = k * sigma_ns
        clock.publish(Clock(clock=stamp_of(ns)))
        states.publish(JointState(header=Header(stamp=stamp_of(ns)), name=a.names, position=q,
                                  velocity=dq))
        if not spin_until(node, lambda: len(answers) > k, a.timeout, 0.001):
            die(f"no answer to sample {k} within {a.timeout} s")
        v = answers[k].data
        print(f"{k},{float(v[0])!r},{float(v[1])!r}", flush=True)
    wall = time.monotonic() - t0
    spin_until(node, lambda: len(refs) >= len(rows), 2.0)
    sent = {k * sigma_ns for k in range(len(rows))}
    print(json.dumps({"samples": len(rows), "answers": len(answers), "wall_s": round(wall, 3),
                      "references_of_sent_stamps": len(refs & sent)}), file=sys.stderr, flush=True)
    return 0


# --------------------------------------------------------------------------------- driver

def driver(node, a) -> int:
    from motor_model import Plant

    cmds = []
    refs = set()
    node.create_subscription(Float64MultiArray, "/motor_voltages", cmds.append, 10)
    node.create_subscription(JointState, "/rodr_controller/reference",
                             lambda m: refs.add(ns_of(m.header.stamp)), 100)
    qos = qos_profile_sensor_data if a.qos == "sensor_data" else 10
    states = node.create_publisher(JointState, "/joint_states", qos)
    # A reader that cannot match this writer never counts as its subscription: with
    # --expect-unmatched only the controller's own writer is awaited.
    ready = lambda: ((a.expect_unmatched or states.get_subscription_count() > 0)  # noqa: E731
                     and (a.wait_for == "reader" or node.count_publishers("/motor_voltages") > 0))
    if not spin_until(node, ready, a.timeout):
        die(f"the controller did not appear within {a.timeout} s")
    period = 1.0 / a.rate
    t0 = time.monotonic()
    model = Plant(5e-5, a.q0, t0)
    v = [0.0, 0.0]
    sent, taken, max_abs, non_finite, over = [], 0, [0.0, 0.0], 0, 0
    deadline = t0
    last_cmd = None  # when the last command was taken
    stop = []  # SIGINT or SIGTERM: end the run as at its duration
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.append(True))
    while deadline < t0 + a.duration and not stop:
        now = time.monotonic()
        if a.command_timeout > 0 and last_cmd is not None and now - last_cmd > a.command_timeout:
            model.advance_to(last_cmd + a.command_timeout, v)
            v, last_cmd = [0.0, 0.0], None
        while taken < len(cmds):  # the newest commands act from now on
            last_cmd = now
            data = list(cmds[taken].data)
            taken += 1
            if len(data) != 2 or not all(math.isfinite(x) for x in data):
                non_finite += 1
                data = [0.0, 0.0]
            over += any(abs(x) > a.voltage_limit for x in data)
            max_abs = [max(m, abs(x)) for m, x in zip(max_abs, data)]
            model.advance_to(now, v)
            v = [min(a.voltage_limit, max(-a.voltage_limit, x)) for x in data]
        if now >= deadline:
            model.advance_to(now, v)
            ns = node.get_clock().now().nanoseconds
            states.publish(JointState(header=Header(stamp=stamp_of(ns)), name=a.names,
                                      position=model.q(), velocity=model.dq()))
            sent.append(ns)
            deadline += period
            if deadline <= time.monotonic():  # late by a period or more: skip, never burst
                deadline += period * (int((time.monotonic() - deadline) / period) + 1)
        rclpy.spin_once(node, timeout_sec=max(0.0, min(deadline - time.monotonic(), period)))
    spin_until(node, lambda: False, 0.3)
    print(json.dumps({"samples_sent": len(sent), "commands_received": len(cmds),
                      "max_abs_v": max_abs, "non_finite_commands": non_finite,
                      "over_limit_commands": over, "references_of_sent_stamps": len(refs & set(sent)),
                      "references": len(refs), "final_q": model.q()}), flush=True)
    return 0


def parse_args(argv):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--timeout", type=float, default=60.0, help="discovery and answer timeout, s")
    sub = p.add_subparsers(dest="mode", required=True)
    e = sub.add_parser("echo")
    e.add_argument("topic")
    e.add_argument("type")
    e.add_argument("--count", type=int, default=0, help="exit after this many (0: run until killed)")
    e.add_argument("--depth", type=int, default=10, help="keep-last depth of the subscription")
    q = sub.add_parser("params")
    q.add_argument("node", help="e.g. rodr_controller")
    q.add_argument("--name", default="trajectory.amplitude_rad")
    q.add_argument("--value", default="[0.6, 0.5]", help="JSON of a value to set (accepted)")
    q.add_argument("--refused", default="[0.8]", help="JSON of a value the node must refuse")
    s = sub.add_parser("plant")
    s.add_argument("--states", required=True, help="CSV of `rodr-offline --csv`")
    s.add_argument("--samples", type=int, default=1000)
    s.add_argument("--sigma", type=float, default=0.001)
    s.add_argument("--names", nargs=2, default=["joint1", "joint2"])
    d = sub.add_parser("driver")
    d.add_argument("--duration", type=float, default=3.0)
    d.add_argument("--rate", type=float, default=1000.0)
    d.add_argument("--voltage-limit", type=float, default=40.0)
    d.add_argument("--q0", type=float, nargs=2, default=[0.0, math.pi / 2])
    d.add_argument("--names", nargs=2, default=["joint1", "joint2"])
    d.add_argument("--qos", choices=["default", "sensor_data"], default="default",
                   help="the /joint_states writer: default (reliable, keep last 10) or "
                        "sensor_data (best effort, keep last 5, as many drivers)")
    d.add_argument("--expect-unmatched", action="store_true",
                   help="start without a matched /joint_states reader")
    d.add_argument("--wait-for", choices=["controller", "reader"], default="controller",
                   help="start once a /joint_states reader matched and a /motor_voltages writer "
                        "exists (controller), or once a reader matched (reader: a tool that "
                        "listens before it commands)")
    d.add_argument("--command-timeout", type=float, default=0.0,
                   help="watchdog: 0 V once no command has come for this long, s (0: none)")
    return p.parse_args(argv)


def main(argv=None) -> int:
    a = parse_args(argv)
    # The driver stops on a signal with its summary (its own handlers); the others as rclpy does.
    handlers = SignalHandlerOptions.NO if a.mode == "driver" else SignalHandlerOptions.ALL
    rclpy.init(args=None, signal_handler_options=handlers)
    node = rclpy.create_node(f"rclpy_peer_{a.mode}")
    try:
        return {"echo": echo, "params": params, "plant": plant, "driver": driver}[a.mode](node, a)
    except KeyboardInterrupt:
        return 0
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    sys.exit(main())
