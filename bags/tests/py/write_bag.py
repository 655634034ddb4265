#!/usr/bin/env python3
"""Writes bags with tools rodr did not write, for rodr's reader to open.

Usage: write_bag.py OUTDIR

Writes
- OUTDIR/rosbag2_dir: a rosbag2 v9 directory (rosbags.rosbag2.Writer, MCAP storage) with
  /joint_states (sensor_msgs/msg/JointState) and /motor_voltages (std_msgs/msg/Float64MultiArray);
- OUTDIR/bare.mcap: a bare MCAP written with mcap_ros2.writer.Writer (same two topics) plus a
  Metadata record;
- OUTDIR/expected.json: what each holds, message by message.
"""

import json
import math
import struct
import sys
from pathlib import Path

N = 250


def bits(x):
    return struct.unpack("<Q", struct.pack("<d", x))[0]


def joint_state(k):
    t = k * 0.004
    return {
        "sec": k * 4_000_000 // 1_000_000_000,
        "nanosec": (k * 4_000_000) % 1_000_000_000,
        "frame_id": "base" if k % 2 else "",
        "name": ["joint1", "joint2"],
        "position": [math.cos(0.3 * t), -math.sin(0.2 * t) + 0.5],
        "velocity": [-0.3 * math.sin(0.3 * t), -0.2 * math.cos(0.2 * t)],
        "effort": [] if k % 3 else [1.5, -2.25],
    }


def voltages(k):
    return {
        "dim": [["motor", 2, 2]],
        "data_offset": 0,
        "data": [10.0 * math.sin(0.01 * k), -3.0 + k * 1e-3],
    }


def main():
    out = Path(sys.argv[1])
    out.mkdir(parents=True, exist_ok=True)
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_JAZZY)
    JointState = ts.types["sensor_msgs/msg/JointState"]
    Header = ts.types["std_msgs/msg/Header"]
    Time = ts.types["builtin_interfaces/msg/Time"]
    F64 = ts.types["std_msgs/msg/Float64MultiArray"]
    Layout = ts.types["std_msgs/msg/MultiArrayLayout"]
    Dim = ts.types["std_msgs/msg/MultiArrayDimension"]
    import numpy as np

    t0 = 1_700_000_000_000_000_000
    expected = {"rosbag2_dir": [], "bare": [], "bare_metadata": {"rodr_test": {"writer": "mcap_ros2", "n": str(N)}}}

    d = out / "rosbag2_dir"
    with Writer(d, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        cj = w.add_connection("/joint_states", JointState.__msgtype__, typestore=ts)
        cv = w.add_connection("/motor_voltages", F64.__msgtype__, typestore=ts)
        for k in range(N):
            j = joint_state(k)
            msg = JointState(
                header=Header(stamp=Time(sec=j["sec"], nanosec=j["nanosec"]), frame_id=j["frame_id"]),
                name=j["name"],
                position=np.array(j["position"], dtype=np.float64),
                velocity=np.array(j["velocity"], dtype=np.float64),
                effort=np.array(j["effort"], dtype=np.float64),
            )
            tj = t0 + k * 4_000_000
            w.write(cj, tj, ts.serialize_cdr(msg, JointState.__msgtype__))
            expected["rosbag2_dir"].append({"topic": "/joint_states", "log_time": tj, "fields": j})
            v = voltages(k)
            vm = F64(
                layout=Layout(dim=[Dim(label=a, size=b, stride=c) for a, b, c in v["dim"]], data_offset=0),
                data=np.array(v["data"], dtype=np.float64),
            )
            tv = tj + 1_000
            w.write(cv, tv, ts.serialize_cdr(vm, F64.__msgtype__))
            expected["rosbag2_dir"].append({"topic": "/motor_voltages", "log_time": tv, "fields": v})

    from mcap_ros2.writer import Writer as McapRos2Writer

    js_def = (
        "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort\n"
        + "=" * 80 + "\nMSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n"
        + "=" * 80 + "\nMSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n"
    )
    f64_def = (
        "MultiArrayLayout layout\nfloat64[] data\n"
        + "=" * 80 + "\nMSG: std_msgs/MultiArrayLayout\nMultiArrayDimension[] dim\nuint32 data_offset\n"
        + "=" * 80 + "\nMSG: std_msgs/MultiArrayDimension\nstring label\nuint32 size\nuint32 stride\n"
    )
    with open(out / "bare.mcap", "wb") as f:
        w = McapRos2Writer(f)
        sj = w.register_msgdef("sensor_msgs/msg/JointState", js_def)
        sv = w.register_msgdef("std_msgs/msg/Float64MultiArray", f64_def)
        w.add_metadata("rodr_test", expected["bare_metadata"]["rodr_test"])
        for k in range(N):
            j = joint_state(k)
            tj = t0 + k * 4_000_000
            w.write_message(
                "/joint_states",
                sj,
                {
                    "header": {"stamp": {"sec": j["sec"], "nanosec": j["nanosec"]}, "frame_id": j["frame_id"]},
                    "name": j["name"],
                    "position": j["position"],
                    "velocity": j["velocity"],
                    "effort": j["effort"],
                },
                log_time=tj,
                publish_time=tj - 500,
            )
            expected["bare"].append({"topic": "/joint_states", "log_time": tj, "fields": j})
            v = voltages(k)
            tv = tj + 2_000
            w.write_message(
                "/motor_voltages",
                sv,
                {
                    "layout": {
                        "dim": [{"label": a, "size": b, "stride": c} for a, b, c in v["dim"]],
                        "data_offset": 0,
                    },
                    "data": v["data"],
                },
                log_time=tv,
                publish_time=tv,
            )
            expected["bare"].append({"topic": "/motor_voltages", "log_time": tv, "fields": v})
        w.finish()

    # Floats as their IEEE-754 bit patterns, so the comparison in Rust is exact.
    for key in ("rosbag2_dir", "bare"):
        for e in expected[key]:
            for field in ("position", "velocity", "effort", "data"):
                if field in e["fields"]:
                    e["fields"][field] = [bits(x) for x in e["fields"][field]]
    (out / "expected.json").write_text(json.dumps(expected))
    print("OK")


if __name__ == "__main__":
    main()
