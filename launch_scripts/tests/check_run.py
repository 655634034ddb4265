"""Checks a run folder written by launch_scripts/paper_sim.sh with readers we did not write.

Usage: check_run.py RUN_DIR SAMPLES
- run.mcap: mcap's reader with CRC validation and the mcap-ros2-support decoder decodes every
  message; rosbags' bare-file Reader lists the topics with their counts; /joint_states has
  exactly SAMPLES messages and /motor_voltages SAMPLES (lockstep: one per sample), or one more
  that is the controller's 0 V when it stops (when the recorder got it before it left);
- summary.json: one JSON object, the DESIGN.md fields, finite and plausible numbers;
- fig2_path.png, fig3_error_norm.png, fig4_voltages.png: PNG files with content.
Prints one JSON line with what it found; exits 1 with a message at the first problem."""
import json
import math
import sys
from pathlib import Path

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.rosbag2 import Reader


def fail(msg):
    print(f"FAIL: {msg}", file=sys.stderr)
    sys.exit(1)


run, samples = Path(sys.argv[1]), int(sys.argv[2])
bag = run / "run.mcap"
if not bag.is_file():
    fail(f"{bag} missing")
counts = {}
last_voltage = None
with open(bag, "rb") as f:
    reader = make_reader(f, validate_crcs=True, decoder_factories=[DecoderFactory()])
    if reader.get_header().profile != "ros2":
        fail("profile is not ros2")
    for _schema, channel, _message, decoded in reader.iter_decoded_messages():
        counts[channel.topic] = counts.get(channel.topic, 0) + 1
        if channel.topic == "/motor_voltages":
            if len(decoded.data) != 2 or not all(math.isfinite(v) and abs(v) <= 40 for v in decoded.data):
                fail(f"bad voltage {list(decoded.data)}")
            last_voltage = list(decoded.data)
with Reader(bag) as r:
    rb = {c.topic: c.msgcount for c in r.connections}
stop_command = counts.get("/motor_voltages") == samples + 1 and last_voltage == [0.0, 0.0]
for topic, expected in (("/joint_states", samples), ("/motor_voltages", samples + stop_command)):
    if counts.get(topic) != expected or rb.get(topic) != expected:
        fail(f"{topic}: mcap {counts.get(topic)}, rosbags {rb.get(topic)}, expected {samples}"
             + (" (+ the 0 V stop command)" if topic == "/motor_voltages" else ""))
summary = json.loads((run / "summary.json").read_text())
fields = ["final_error_norm_m", "max_error_norm_last_period_m", "max_abs_error_x_after_10s_m",
          "max_abs_error_y_after_10s_m", "wall_time_s"]
for k in fields:
    if not (isinstance(summary.get(k), (int, float)) and math.isfinite(summary[k]) and summary[k] >= 0):
        fail(f"summary {k} = {summary.get(k)!r}")
if summary["samples"] != samples:
    fail(f"summary samples {summary['samples']} != {samples}")
if not all(0 < v <= 40 for v in summary["max_abs_voltage_v"]):
    fail(f"summary max_abs_voltage_v {summary['max_abs_voltage_v']}")
if not summary["final_error_norm_m"] < 2.0:
    fail("end-point error larger than the arm")
for png in ("fig2_path.png", "fig3_error_norm.png", "fig4_voltages.png"):
    data = (run / png).read_bytes()
    if not (data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000):
        fail(f"{png}: not a PNG with content ({len(data)} bytes)")
print(json.dumps({"counts": counts, "rosbags_counts": rb, "summary": summary}))
