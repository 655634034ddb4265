#!/usr/bin/env python3
"""Like `ros2 topic echo`: subscribes a ROS 2 topic over Cyclone DDS and prints each message as one
JSON line (ROS field names, plus "_recv_time": time.monotonic() at reception and
"_source_time_ns": the writer's source timestamp in Unix ns).

Exit codes: 0 after --count messages (or at --timeout / SIGINT / SIGTERM when no --count is
given); 1 when --wait-publisher or --timeout runs out first (message on stderr); 2 on a usage error.
See README.md.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import ddsutil  # noqa: E402
import ros_types  # noqa: E402
from cyclonedds.core import InstanceState, ReadCondition, SampleState, ViewState, WaitSet  # noqa: E402
from cyclonedds.sub import DataReader  # noqa: E402
from cyclonedds.topic import Topic  # noqa: E402

ECHO_TYPES = (
    "sensor_msgs/msg/JointState",
    "std_msgs/msg/Float64MultiArray",
    "rosgraph_msgs/msg/Clock",
    "rcl_interfaces/msg/Log",
    "rcl_interfaces/msg/ParameterEvent",
)


def parse_args(argv):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--topic", required=True, help="ROS topic, e.g. /motor_voltages (DDS rt/motor_voltages)")
    p.add_argument("--type", required=True, help="ROS type: " + ", ".join(ECHO_TYPES))
    p.add_argument("--count", type=int, default=None, help="exit 0 after this many messages")
    p.add_argument("--timeout", type=float, default=None,
                   help="seconds (counted after --wait-publisher) to reach --count; exit 1 if not reached")
    p.add_argument("--wait-publisher", type=float, default=None, metavar="S",
                   help="first wait up to S s for a matched publisher; exit 1 if none")
    p.add_argument("--qos-reliability", choices=["reliable", "best_effort"], default="reliable")
    p.add_argument("--qos-durability", choices=["volatile", "transient_local"], default="volatile")
    p.add_argument("--qos-depth", type=int, default=10)
    args = p.parse_args(argv)
    if args.count is not None and args.count < 1:
        p.error("--count must be >= 1")
    for name in ("timeout", "wait_publisher"):
        v = getattr(args, name)
        if v is not None and not v >= 0:
            p.error(f"--{name.replace('_', '-')} must be >= 0")
    return args


def main(argv=None) -> int:
    args = parse_args(argv)
    try:
        msg_type = ros_types.message_type(args.type)
        canonical = [k for k, v in ros_types.MESSAGE_TYPES.items() if v is msg_type][0]
        if canonical not in ECHO_TYPES:
            raise KeyError(f"echo supports {', '.join(ECHO_TYPES)}, not {args.type}")
        dds_topic = ros_types.topic_dds_name(args.topic)
        reader_qos = ddsutil.qos(args.qos_reliability, args.qos_durability, args.qos_depth)
    except (KeyError, ValueError, ddsutil.UsageError) as e:
        ddsutil.die(f"echo: {e.args[0] if e.args else e}", 2)

    stop = {"flag": False}

    def on_signal(_sig, _frame):
        stop["flag"] = True

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)

    try:
        dp = ddsutil.participant()
    except ddsutil.UsageError as e:
        ddsutil.die(f"echo: {e}", 2)
    topic = Topic(dp, dds_topic, msg_type)
    reader = DataReader(dp, topic, qos=reader_qos)

    if args.wait_publisher is not None:
        ok = ddsutil.wait_until(lambda: stop["flag"] or ddsutil.reader_matched(reader) > 0, args.wait_publisher)
        if not ok:
            ddsutil.die(f"echo: no publisher of {dds_topic} ({canonical}) matched within {args.wait_publisher} s")

    cond = ReadCondition(reader, SampleState.Any | ViewState.Any | InstanceState.Any)
    ws = WaitSet(dp)
    ws.attach(cond)
    end = None if args.timeout is None else time.monotonic() + args.timeout
    received = 0
    out = sys.stdout
    while not stop["flag"]:
        now = time.monotonic()
        if end is not None and now >= end:
            break
        wait_s = 0.1 if end is None else min(0.1, end - now)
        ws.wait(max(0, int(wait_s * 1e9)))
        try:
            samples = reader.take(N=256)
        except Exception as e:  # a sample that does not decode: report, keep going
            print(f"echo: cannot decode a sample: {e}", file=sys.stderr, flush=True)
            continue
        recv = time.monotonic()
        for s in samples:
            info = s.sample_info
            if not info.valid_data:
                continue
            d = ddsutil.to_jsonable(s)
            d["_recv_time"] = recv
            d["_source_time_ns"] = info.source_timestamp
            out.write(json.dumps(d, allow_nan=False) + "\n")
            received += 1
            if args.count is not None and received >= args.count:
                out.flush()
                return 0
        out.flush()
    if args.count is None:
        return 0
    why = "interrupted" if stop["flag"] else "timeout"
    ddsutil.die(
        f"echo: {why}: {received} of {args.count} messages on {dds_topic} ({canonical}) in {args.timeout} s"
        f" (matched publishers: {ddsutil.reader_matched(reader)})"
    )
    return 1


if __name__ == "__main__":
    sys.exit(main())
