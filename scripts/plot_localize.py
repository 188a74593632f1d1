#!/usr/bin/env python3
"""Draws `formation localize`'s estimate against the truth: the paths on the map and the error over time.

Usage: plot_localize.py OUT.png TRUTH.csv LABEL=DIR [LABEL=DIR ...]
Each DIR is a `formation localize --out` folder (its estimate.csv and summary.json) run against TRUTH.csv.
"""
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def main():
    out, truth_file, runs = sys.argv[1], sys.argv[2], sys.argv[3:]
    truth = np.genfromtxt(truth_file, delimiter=",", names=True)
    fig, (ax_map, ax_err) = plt.subplots(1, 2, figsize=(12, 5), gridspec_kw={"width_ratios": [1, 1.4]})
    ax_map.plot(truth["x"], truth["y"], color="0.4", lw=2.5, label="motion capture")
    for run in runs:
        label, folder = run.split("=", 1)
        est = np.genfromtxt(os.path.join(folder, "estimate.csv"), delimiter=",", names=True)
        rmse = json.load(open(os.path.join(folder, "summary.json")))["truth"]["position_rmse"]
        x = np.interp(est["t"], truth["t"], truth["x"])
        y = np.interp(est["t"], truth["t"], truth["y"])
        ax_map.plot(est["x"], est["y"], lw=0.8, label=f"{label}: RMSE {rmse:.3f} m")
        ax_err.plot(est["t"], np.hypot(est["x"] - x, est["y"] - y), lw=0.6, label=label)
    ax_map.set_aspect("equal")
    ax_map.set_xlabel("x [m]")
    ax_map.set_ylabel("y [m]")
    ax_map.legend(fontsize=8)
    ax_err.set_xlabel("t [s]")
    ax_err.set_ylabel("position error [m]")
    ax_err.set_ylim(0, 0.5)
    ax_err.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=110)


if __name__ == "__main__":
    main()
