#!/usr/bin/env python3
"""Max end-point error of each period of a lockstep run, from `rodr-bag export --csv` output.

    rodr-bag export BAG --csv DIR && bench/period_max_error.py DIR [--period 20] [--links 1,1]

Pairs each /joint_states sample with the /rodr_controller/reference sample of the same stamp (a
lockstep reference is stamped like the state it answers), takes |P_d - P| of the two-link arm's
end point, and prints the max of each period: a few of them, the range over periods 2..n, the max
of each half and a least-squares slope over periods 2..n (drift shows as a slope). Standard
library only.
"""
import argparse
import csv
import math
import os


def end_point(q1, q2, l1, l2):
    return (l1 * math.cos(q1) + l2 * math.cos(q1 + q2), l1 * math.sin(q1) + l2 * math.sin(q1 + q2))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("dir")
    ap.add_argument("--period", type=float, default=20.0)
    ap.add_argument("--links", default="1,1")
    a = ap.parse_args()
    l1, l2 = (float(x) for x in a.links.split(","))
    ref = {}
    with open(os.path.join(a.dir, "rodr_controller_reference.csv")) as f:
        rows = csv.reader(f)
        next(rows)
        for row in rows:
            ref[row[0]] = (float(row[3]), float(row[4]))
    worst = {}
    paired = 0
    with open(os.path.join(a.dir, "joint_states.csv")) as f:
        rows = csv.reader(f)
        next(rows)
        for row in rows:
            d = ref.get(row[0])
            if d is None:
                continue
            paired += 1
            p = end_point(float(row[3]), float(row[4]), l1, l2)
            pd = end_point(d[0], d[1], l1, l2)
            e = math.hypot(p[0] - pd[0], p[1] - pd[1])
            k = int(float(row[0]) // a.period)
            worst[k] = max(worst.get(k, 0.0), e)
    ks = sorted(worst)
    n = len(ks)
    print(f"{paired} samples paired, {n} periods of {a.period:g} s")
    shown = sorted({0, 1, 2, n // 10, n // 4, n // 2, 3 * n // 4, n - 2, n - 1} & set(ks))
    print("max error of period: " + ", ".join(f"{k + 1}: {worst[k]:.3e} m" for k in shown))
    late = [k for k in ks if k >= 1]
    if len(late) >= 2:
        vals = [worst[k] for k in late]
        half = len(late) // 2
        mk = sum(late) / len(late)
        mv = sum(vals) / len(vals)
        slope = sum((k - mk) * (v - mv) for k, v in zip(late, vals)) / sum((k - mk) ** 2 for k in late)
        print(f"periods 2-{n}: min {min(vals):.3e}, max {max(vals):.3e} m; max of periods 2-{late[half - 1] + 1} "
              f"{max(vals[:half]):.3e}, of {late[half] + 1}-{n} {max(vals[half:]):.3e} m; "
              f"slope {slope:.2e} m per period")


if __name__ == "__main__":
    main()
