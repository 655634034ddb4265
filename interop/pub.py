#!/usr/bin/env python3
"""Like `ros2 topic pub`: publishes a message given as JSON (ROS field names) on a ROS 2 topic over
Cyclone DDS, --count times at --rate, after waiting for a matched subscriber.

Exit codes: 0 when all messages were written (and acknowledged by the matched reliable readers
within 2 s); 1 when no subscriber matched within --wait-subscriber (message on stderr); 2 on a
usage error. See README.md.
"""

import argparse
import json
import os
import signal
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import ddsutil  # noqa: E402
import ros_types  # noqa: E402
from cyclonedds.pub import DataWriter  # noqa: E402
from cyclonedds.topic import Topic  # noqa: E402
from cyclonedds.util import duration  # noqa: E402


def parse_args(argv):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--topic", required=True, help="ROS topic, e.g. /motor_voltages")
    p.add_argument("--type", required=True, help="ROS type, e.g. std_msgs/msg/Float64MultiArray")
    p.add_argument("--msg", default="{}", help='the message as JSON, e.g. \'{"data": [1.0, -2.0]}\'')
    p.add_argument("--count", type=int, default=1, help="messages to send (default 1)")
    p.add_argument("--rate", type=float, default=10.0, help="Hz (default 10)")
    p.add_argument("--wait-subscriber", type=float, default=10.0, metavar="S",
                   help="wait up to S s for a matched subscriber (default 10); exit 1 if none")
    p.add_argument("--grace", type=float, default=0.2, metavar="S",
                   help="after the match, wait S s more (the peer may not have matched us yet; default 0.2)")
    p.add_argument("--qos-reliability", choices=["reliable", "best_effort"], default="reliable")
    p.add_argument("--qos-durability", choices=["volatile", "transient_local"], default="volatile")
    p.add_argument("--qos-depth", type=int, default=10)
    a = p.parse_args(argv)
    if a.count < 1:
        p.error("--count must be >= 1")
    if not a.rate > 0:
        p.error("--rate must be > 0")
    return a


def main(argv=None) -> int:
    a = parse_args(argv)
    try:
        cls = ros_types.message_type(a.type)
        msg = ddsutil.from_jsonable(cls, json.loads(a.msg))
        dds_topic = ros_types.topic_dds_name(a.topic)
        wqos = ddsutil.qos(a.qos_reliability, a.qos_durability, a.qos_depth)
    except (KeyError, ValueError, ddsutil.UsageError) as e:
        ddsutil.die(f"pub: {e.args[0] if e.args else e}", 2)
    stop = {"flag": False}
    signal.signal(signal.SIGINT, lambda *_: stop.update(flag=True))
    signal.signal(signal.SIGTERM, lambda *_: stop.update(flag=True))
    try:
        dp = ddsutil.participant()
    except ddsutil.UsageError as e:
        ddsutil.die(f"pub: {e}", 2)
    writer = DataWriter(dp, Topic(dp, dds_topic, cls), qos=wqos)
    if not ddsutil.wait_until(lambda: stop["flag"] or ddsutil.writer_matched(writer) > 0, a.wait_subscriber) \
            or ddsutil.writer_matched(writer) == 0:
        ddsutil.die(f"pub: no subscriber of {dds_topic} matched within {a.wait_subscriber} s")
    time.sleep(max(0.0, a.grace))
    t0 = time.monotonic()
    for k in range(a.count):
        if stop["flag"]:
            break
        deadline = t0 + k / a.rate
        while (now := time.monotonic()) < deadline:
            time.sleep(deadline - now)
        writer.write(msg)
    writer.wait_for_acks(duration(seconds=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
