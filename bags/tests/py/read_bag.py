#!/usr/bin/env python3
"""Reads a bag written by rodr's BagWriter with three independent readers and checks it
against the expected content (JSON written by the Rust test).

Usage: read_bag.py BAG EXPECTED.json   (BAG: a .mcap, or a rosbag2 directory of them)

Checks:
1. mcap.reader.make_reader(validate_crcs=True) + mcap_ros2 DecoderFactory: profile ros2,
   statistics, every message decoded with the right values, in log-time order;
2. rosbags.rosbag2.Reader on the bare file or directory: connections, types, counts, parsed QoS;
3. rosbags.highlevel.AnyReader: decodes every message with the embedded definitions;
4. get_typestore(Stores.ROS2_JAZZY).deserialize_cdr on the raw bytes of JointState and
   Float64MultiArray (the canonical Jazzy types, not the embedded definitions).
Types compared field by field: JointState, Float64MultiArray, Clock, and (some fields) Log and
ParameterEvent. A topic's expected "durability" is "volatile" unless given.
Exits 1 with a message at the first mismatch.
"""

import json
import sys
from pathlib import Path


def fail(msg):
    print(f"FAIL: {msg}", file=sys.stderr)
    sys.exit(1)


def check(cond, msg):
    if not cond:
        fail(msg)


def as_plain(msg, ros_type):
    """A decoded message (any reader's object) as the expected JSON's plain form."""
    if ros_type == "sensor_msgs/msg/JointState":
        return {
            "sec": int(msg.header.stamp.sec),
            "nanosec": int(msg.header.stamp.nanosec),
            "frame_id": str(msg.header.frame_id),
            "name": [str(n) for n in msg.name],
            "position": [float(x) for x in msg.position],
            "velocity": [float(x) for x in msg.velocity],
            "effort": [float(x) for x in msg.effort],
        }
    if ros_type == "std_msgs/msg/Float64MultiArray":
        return {
            "dim": [[str(d.label), int(d.size), int(d.stride)] for d in msg.layout.dim],
            "data_offset": int(msg.layout.data_offset),
            "data": [float(x) for x in msg.data],
        }
    if ros_type == "rosgraph_msgs/msg/Clock":
        return {"sec": int(msg.clock.sec), "nanosec": int(msg.clock.nanosec)}
    if ros_type == "rcl_interfaces/msg/Log":
        return {
            "sec": int(msg.stamp.sec),
            "nanosec": int(msg.stamp.nanosec),
            "level": int(msg.level),
            "name": str(msg.name),
            "msg": str(msg.msg),
        }
    if ros_type == "rcl_interfaces/msg/ParameterEvent":
        return {
            "node": str(msg.node),
            "changed": [str(p.name) for p in msg.changed_parameters],
            "new": [str(p.name) for p in msg.new_parameters],
        }
    fail(f"unexpected type {ros_type}")


def mcap_files(bag):
    """The MCAP files of a bare file or a rosbag2 directory, in metadata.yaml's order."""
    if not bag.is_dir():
        return [bag]
    from ruamel.yaml import YAML

    info = YAML(typ="safe").load((bag / "metadata.yaml").read_text())
    info = info["rosbag2_bagfile_information"]
    check(info["version"] == 9 and info["storage_identifier"] == "mcap", "metadata.yaml header")
    return [bag / p for p in info["relative_file_paths"]]


def read_mcap_file(path, exp_topics, exp_msgs, n, last, counts, meta, raw):
    """Checks one MCAP file's header, channels and messages (the next ones of exp_msgs from
    #n on); adds to counts, meta and raw; returns the next n and the last log time."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    with open(path, "rb") as f:
        reader = make_reader(f, validate_crcs=True, decoder_factories=[DecoderFactory()])
        header = reader.get_header()
        check(header.profile == "ros2", f"profile {header.profile!r}")
        check("rodr" in header.library, f"library {header.library!r}")
        summary = reader.get_summary()
        check(summary is not None and summary.statistics is not None, f"{path}: no statistics")
        stats = summary.statistics
        by_topic = {c.topic: c for c in summary.channels.values()}
        for topic, t in exp_topics.items():
            ch = by_topic.get(topic)
            check(ch is not None, f"mcap {path}: no channel {topic}")
            check(ch.message_encoding == "cdr", f"{topic}: encoding {ch.message_encoding}")
            schema = summary.schemas[ch.schema_id]
            check(schema.name == t["type"], f"{topic}: schema {schema.name}")
            check(schema.encoding == "ros2msg", f"{topic}: schema encoding {schema.encoding}")
            counts[topic] = counts.get(topic, 0) + stats.channel_message_counts.get(ch.id, 0)
            check(ch.metadata.get("topic_type_hash", "").startswith("RIHS01_"),
                  f"{topic}: no topic_type_hash")
            check("offered_qos_profiles" in ch.metadata, f"{topic}: no offered_qos_profiles")
        meta.update({m.name: dict(m.metadata) for m in reader.iter_metadata()})
        in_file = 0
        for schema, channel, message, decoded in reader.iter_decoded_messages(log_time_order=True):
            check(n < len(exp_msgs), f"mcap: more than {len(exp_msgs)} messages")
            e = exp_msgs[n]
            check(channel.topic == e["topic"], f"mcap #{n}: topic {channel.topic} != {e['topic']}")
            check(message.log_time == e["log_time"], f"mcap #{n}: log_time")
            check(message.publish_time == e["publish_time"], f"mcap #{n}: publish_time")
            check(message.log_time >= last, "log-time order")
            last = message.log_time
            got = as_plain(decoded, schema.name)
            check(got == e["fields"], f"mcap #{n} {channel.topic}: {got} != {e['fields']}")
            raw.setdefault(schema.name, []).append((bytes(message.data), e["fields"]))
            n += 1
            in_file += 1
        check(stats.message_count == in_file, f"{path}: statistics {stats.message_count}")
    return n, last


def main():
    if len(sys.argv) != 3:
        fail("usage: read_bag.py BAG EXPECTED.json")
    bag = Path(sys.argv[1])
    expected = json.loads(Path(sys.argv[2]).read_text())
    exp_msgs = expected["messages"]
    exp_topics = expected["topics"]

    # 1. mcap + mcap_ros2, CRCs validated, file by file (a split bag's files in metadata.yaml's
    #    order, each a complete MCAP with every channel).
    files = mcap_files(bag)
    counts, meta, raw, n, last = {}, {}, {}, 0, -1
    for path in files:
        n, last = read_mcap_file(path, exp_topics, exp_msgs, n, last, counts, meta, raw)
    for topic, t in exp_topics.items():
        check(counts.get(topic, 0) == t["count"], f"mcap {topic}: count {counts.get(topic, 0)}")
    check(meta == expected["metadata"], f"metadata {meta} != {expected['metadata']}")
    check(n == len(exp_msgs), f"mcap: {n} messages")
    print(f"mcap+mcap_ros2: {n} messages decoded in {len(files)} file(s), CRCs valid")

    # 2. rosbags.rosbag2.Reader on the bare file or the directory (its metadata.yaml).
    from rosbags.interfaces import QosDurability, QosHistory, QosReliability
    from rosbags.rosbag2 import Reader

    with Reader(bag) as r:
        conns = {c.topic: c for c in r.connections}
        check(set(conns) == set(exp_topics), f"rosbags topics {sorted(conns)}")
        for topic, t in exp_topics.items():
            c = conns[topic]
            check(c.msgtype == t["type"], f"rosbags {topic}: {c.msgtype}")
            check(c.msgcount == t["count"], f"rosbags {topic}: count {c.msgcount}")
            check(c.ext.serialization_format == "cdr", f"rosbags {topic}: format")
            qos = c.ext.offered_qos_profiles
            check(len(qos) == 1, f"rosbags {topic}: {len(qos)} QoS profiles")
            q = qos[0]
            check(q.history == QosHistory.KEEP_LAST, f"{topic}: history {q.history}")
            check(q.depth == t["depth"], f"{topic}: depth {q.depth}")
            check(q.reliability == QosReliability.RELIABLE, f"{topic}: {q.reliability}")
            want_durability = {
                "volatile": QosDurability.VOLATILE,
                "transient_local": QosDurability.TRANSIENT_LOCAL,
            }[t.get("durability", "volatile")]
            check(q.durability == want_durability, f"{topic}: {q.durability}")
            check(q.deadline.sec == 9223372036 and q.deadline.nsec == 854775807, "deadline")
        check(r.message_count == len(exp_msgs), f"rosbags message_count {r.message_count}")
    print(f"rosbags Reader: {len(conns)} connections, QoS parsed")

    # 3. AnyReader: decode with the embedded definitions.
    from rosbags.highlevel import AnyReader

    with AnyReader([bag]) as ar:
        n = 0
        for conn, timestamp, rawdata in ar.messages():
            e = exp_msgs[n]
            check(conn.topic == e["topic"] and timestamp == e["log_time"], f"AnyReader #{n}")
            got = as_plain(ar.deserialize(rawdata, conn.msgtype), conn.msgtype)
            check(got == e["fields"], f"AnyReader #{n}: {got} != {e['fields']}")
            n += 1
        check(n == len(exp_msgs), f"AnyReader: {n} messages")
    print(f"rosbags AnyReader: {n} messages decoded")

    # 4. The canonical Jazzy types accept the raw bytes.
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_JAZZY)
    for ros_type in ("sensor_msgs/msg/JointState", "std_msgs/msg/Float64MultiArray"):
        items = raw.get(ros_type, [])
        check(items, f"no {ros_type} messages")
        for data, fields in items:
            got = as_plain(ts.deserialize_cdr(data, ros_type), ros_type)
            check(got == fields, f"typestore {ros_type}: {got} != {fields}")
            back = ts.serialize_cdr(ts.deserialize_cdr(data, ros_type), ros_type)
            check(bytes(back) == data, f"typestore {ros_type}: re-serialized bytes differ")
    print("rosbags typestore ROS2_JAZZY: raw JointState and Float64MultiArray bytes accepted")
    print("OK")


if __name__ == "__main__":
    main()
