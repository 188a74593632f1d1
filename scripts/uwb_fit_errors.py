#!/usr/bin/env python3
"""Fits the simulator's range-error keys to real ranges: per-anchor bias, Gaussian noise, NLOS tail.

Usage: uwb_fit_errors.py RANGES.csv TRUTH_BODY.csv
RANGES.csv and TRUTH_BODY.csv as scripts/uwb_cuhk_convert.py writes them (t, anchor, tag, range and
t, x, y, heading); the anchors and tags are the CUHK-SZ planar set's. Each range's error is the range
less the true distance from the tag (placed by the motion-capture pose) to its anchor. Prints the uwb keys:
anchor_bias (each anchor's median error), range_noise_std (1.4826 x the median absolute deviation of the
rest, the Gaussian core), outlier_probability (the share beyond 3 sigma), outlier_magnitude (the mean excess
of those over 3 sigma: an exponential tail), loss_probability (the share of missing ranges).
"""
import sys

import numpy as np

sys.path.insert(0, __file__.rsplit("/", 1)[0])
from uwb_cuhk_convert import ANCHORS, TAGS  # noqa: E402


def main():
    ranges = np.genfromtxt(sys.argv[1], delimiter=",", names=True)
    truth = np.genfromtxt(sys.argv[2], delimiter=",", names=True)
    x = np.interp(ranges["t"], truth["t"], truth["x"])
    y = np.interp(ranges["t"], truth["t"], truth["y"])
    heading = np.interp(ranges["t"], truth["t"], np.unwrap(truth["heading"]))
    tag = TAGS[ranges["tag"].astype(int)]
    anchor = ANCHORS[ranges["anchor"].astype(int)]
    c, s = np.cos(heading), np.sin(heading)
    tag_x = x + c * tag[:, 0] - s * tag[:, 1]
    tag_y = y + s * tag[:, 0] + c * tag[:, 1]
    height = 0.9734 + tag[:, 2]
    distance = np.sqrt((tag_x - anchor[:, 0]) ** 2 + (tag_y - anchor[:, 1]) ** 2 + (height - anchor[:, 2]) ** 2)
    error = ranges["range"] - distance
    a = ranges["anchor"].astype(int)
    bias = np.array([np.median(error[a == i]) for i in range(len(ANCHORS))])
    rest = error - bias[a]
    sigma = 1.4826 * np.median(np.abs(rest - np.median(rest)))
    tail = rest > 3.0 * sigma
    rounds = len(np.unique(ranges["t"]))
    loss = 1.0 - len(ranges) / (rounds * len(ANCHORS) * len(np.unique(ranges["tag"])))
    print(f"# fitted to {len(ranges)} ranges: error mean {error.mean():+.3f} m, median {np.median(error):+.3f} m, "
          f"p99 {np.percentile(error, 99):+.3f} m")
    print("uwb:")
    print("  anchor_bias: [" + ", ".join(f"{b:.3f}" for b in bias) + "]")
    print(f"  range_noise_std: {sigma:.3f}")
    print(f"  outlier_probability: {tail.mean():.4f}")
    print("  outlier_distribution: exponential")
    print(f"  outlier_magnitude: {(rest[tail] - 3.0 * sigma).mean():.3f}")
    print(f"  loss_probability: {max(loss, 0.0):.4f}")


if __name__ == "__main__":
    main()
