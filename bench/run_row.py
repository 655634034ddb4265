#!/usr/bin/env python3
"""One real-time run's JSON line for the benchmarks (bench/realtime_tracking.sh,
bench/driver_check_tracking.sh): the recording's ground truth (DIR/summary.json, `rodr-bag report
--json`), the plant's summary (DIR/plant.out) and the controller's (CONTROLLER_OUT, default
DIR/ctl.out), each the last JSON line of its file.

    run_row.py DIR RUN [CONTROLLER_OUT]
"""
import json
import os
import sys


def last_json(path):
    try:
        lines = [line for line in open(path) if line.startswith("{")]
        return json.loads(lines[-1]) if lines else {}
    except OSError:
        return {}


def main(argv):
    d, i = argv[1], int(argv[2])
    ctl_out = argv[3] if len(argv) > 3 else f"{d}/ctl.out"
    s, c, p = last_json(f"{d}/summary.json"), last_json(ctl_out), last_json(f"{d}/plant.out")
    row = {"run": i, "secure": os.environ.get("ROS_SECURITY_ENABLE") == "true",
           "max_error_last_period_m": s.get("max_error_norm_last_period_m"),
           "rms_error_after_10s_m": s.get("rms_error_norm_after_10s_m"),
           "final_error_m": s.get("final_error_norm_m"),
           "settle_time_s": s.get("settle_time_s"),
           "max_abs_voltage_v": s.get("max_abs_voltage_v"),
           "saturated_samples": s.get("saturated_samples"),
           "saturated_after_1s": s.get("saturated_samples_after_1s"),
           "samples": s.get("samples"),
           "plant_watchdog_substeps": p.get("watchdog_substeps"),
           "plant_late_commands": p.get("late_commands"),
           "plant_actuation_delay_us": p.get("actuation_delay"),
           "plant_publish_lateness_us": p.get("publish_lateness"),
           "plant_held_periods": p.get("held_periods"),
           "plant_held_before_first_command": p.get("held_before_first_command"),
           "controller_state_age_us": c.get("state_age"),
           "controller_response_us": c.get("response"),
           "controller_gaps": c.get("gaps"), "controller_repeated": c.get("repeated_states"),
           "controller_steps": c.get("commanded"),
           "dir": d}
    if not s:
        try:
            row["error"] = open(f"{d}/report.err").read().strip()[-300:]
        except OSError:
            row["error"] = "no report"
    print(json.dumps(row))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
