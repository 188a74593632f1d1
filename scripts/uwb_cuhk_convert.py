#!/usr/bin/env python3
"""Converts the CUHK-SZ planar UWB data set (LIAS-CUHKSZ/Efficient-Pose-Estimation-via-UWB-measurements,
Planar_Dataset/Dynamic, MIT licence) to the files `formation localize` reads, and estimates the offset of the
UWB clock behind the motion-capture clock.

Usage: uwb_cuhk_convert.py UWB.csv MOCAP.csv OUT_DIR [--seconds S] [--every N]

Writes OUT_DIR/ranges.csv (t, anchor, tag, range: every tag), OUT_DIR/ranges_t1.csv (tag T1 only),
OUT_DIR/truth_body.csv (t, x, y, heading of the body) and OUT_DIR/truth_t1.csv (tag T1's position), with
t in s from the first UWB row on the UWB clock; the truth is shifted onto that clock. --seconds keeps the
first S seconds, --every keeps every N-th UWB and motion-capture row (the excerpt under tests/data/).
"""
import argparse
import datetime
import math
import os

import numpy as np

ANCHORS = np.array([(-3.4203, 3.0053, 1.0442), (0.0016, 3.0110, 1.0446), (3.6056, 2.9795, 1.0463),
                    (3.6011, -0.0008, 1.0422), (3.5674, -3.0087, 1.0443), (-0.0072, -2.9652, 1.0444),
                    (-3.4673, -2.9587, 1.0445), (-3.4858, -0.0098, 1.0457)])
TAGS = np.array([(-0.0689, -0.1423, 0.0011), (-0.0750, 0.1402, 0.0016), (0.2034, 0.1451, -0.0008)])


def seconds(stamp):
    return datetime.datetime.strptime(stamp.strip(), "%Y-%m-%d %H:%M:%S.%f").timestamp()


def read_uwb(path):
    times, ranges = [], []
    with open(path) as f:
        for line in f:
            fields = line.rstrip("\n").split(",")
            if len(fields) < 25:
                continue
            times.append(seconds(fields[0]))
            ranges.append([float(v) if v.strip() else math.nan for v in fields[1:25]])
    return np.array(times), np.array(ranges)


def read_mocap(path):
    rows = []
    with open(path) as f:
        next(f)
        for line in f:
            fields = line.rstrip("\n").split(",")
            q = [float(v) for v in fields[4:8]]
            rows.append([seconds(fields[0]), float(fields[1]), float(fields[2]), float(fields[3]),
                         2.0 * math.atan2(q[2], q[1])])
    return np.array(rows)


def tag_positions(truth, tag):
    c, s = np.cos(truth[:, 4]), np.sin(truth[:, 4])
    return np.stack([truth[:, 1] + c * tag[0] - s * tag[1], truth[:, 2] + s * tag[0] + c * tag[1]], axis=1)


def least_squares_fixes(ranges, tag_height):
    """Gauss-Newton per row on T1's ranges with one global bias removed: only to align the two clocks."""
    fixes = np.full((len(ranges), 2), np.nan)
    for i, row in enumerate(ranges):
        ok = np.isfinite(row)
        if ok.sum() < 3:
            continue
        a, r = ANCHORS[ok], row[ok] - 0.17
        p = a[:, :2].mean(axis=0)
        for _ in range(10):
            d = np.column_stack([p - a[:, :2], tag_height - a[:, 2]])
            rho = np.linalg.norm(d, axis=1)
            jac = d[:, :2] / rho[:, None]
            step = np.linalg.lstsq(jac, r - rho, rcond=None)[0]
            p = p + step
            if np.linalg.norm(step) < 1e-6:
                break
        fixes[i] = p
    return fixes


def clock_offset(uwb_t, fixes, truth, t1):
    """The shift of the UWB clock behind the motion capture's that best lines the fixes up with the truth."""
    best = (math.inf, 0.0)
    ok = np.isfinite(fixes[:, 0])
    for shift in np.arange(-0.5, 0.5001, 0.005):
        x = np.interp(uwb_t[ok] + shift, truth[:, 0], t1[:, 0])
        y = np.interp(uwb_t[ok] + shift, truth[:, 0], t1[:, 1])
        rmse = math.sqrt(np.mean((fixes[ok, 0] - x) ** 2 + (fixes[ok, 1] - y) ** 2))
        best = min(best, (rmse, shift))
    return best[1], best[0]


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("uwb")
    parser.add_argument("mocap")
    parser.add_argument("out")
    parser.add_argument("--seconds", type=float, default=math.inf)
    parser.add_argument("--every", type=int, default=1)
    args = parser.parse_args()

    uwb_t, ranges = read_uwb(args.uwb)
    truth = read_mocap(args.mocap)
    tag_height = float(np.median(truth[:, 3])) + TAGS[0, 2]
    t1 = tag_positions(truth, TAGS[0])
    shift, rmse = clock_offset(uwb_t, least_squares_fixes(ranges[:, 0::3], tag_height), truth, t1)
    print(f"UWB clock {shift:.3f} s behind the motion capture (least-squares T1 RMSE {rmse:.3f} m there); "
          f"body height {np.median(truth[:, 3]):.4f} m")

    origin = uwb_t[0]
    keep = (uwb_t - origin <= args.seconds) & (np.arange(len(uwb_t)) % args.every == 0)
    os.makedirs(args.out, exist_ok=True)
    with open(os.path.join(args.out, "ranges.csv"), "w") as all_tags, \
            open(os.path.join(args.out, "ranges_t1.csv"), "w") as only_t1:
        all_tags.write("t,anchor,tag,range\n")
        only_t1.write("t,anchor,range\n")
        for t, row in zip(uwb_t[keep] - origin, ranges[keep]):
            for j, r in enumerate(row):
                if math.isfinite(r):
                    all_tags.write(f"{t:.3f},{j // 3},{j % 3},{r:g}\n")
                    if j % 3 == 0:
                        only_t1.write(f"{t:.3f},{j // 3},{r:g}\n")
    truth_t = truth[:, 0] - shift - origin
    window = (truth_t >= -0.5) & (truth_t <= (uwb_t[keep][-1] - origin) + 0.5) & \
        (np.arange(len(truth_t)) % args.every == 0)
    with open(os.path.join(args.out, "truth_body.csv"), "w") as body, \
            open(os.path.join(args.out, "truth_t1.csv"), "w") as tag:
        body.write("t,x,y,heading\n")
        tag.write("t,x,y\n")
        for t, row, p in zip(truth_t[window], truth[window], t1[window]):
            body.write(f"{t:.3f},{row[1]:.4f},{row[2]:.4f},{row[4]:.4f}\n")
            tag.write(f"{t:.3f},{p[0]:.4f},{p[1]:.4f}\n")


if __name__ == "__main__":
    main()
