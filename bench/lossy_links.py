#!/usr/bin/env python3
"""The formation over lossy and late links (docs/dds.md, "Lossy links"): `formation launch --rate 1` under
emulated loss (independent and Gilbert–Elliott bursts at 10, 30, 50 %) and latency (50, 100, 200 ms with
a jitter of a fifth of it), against the lossless run. Prints the table of docs/dds.md: formation RMS
error, the followers' worst tracking error, the longest a follower spent braking or held for lack of its
leader's states, and the real-time factor the run kept. Not a test: the numbers depend on the machine.

    bench/lossy_links.py [--formation build-dev/formation] [--scenario FILE] [--rate 1] [--only NAME,...]

The default scenario lasts about 207 s of simulated time, so at --rate 1 the ten runs take about
35 minutes; --scenario dds/tests/scenarios/short.yaml (75 s) is the shorter measurement.
"""

import argparse
import csv
import json
import os
import subprocess
import sys
import tempfile


def bursty(mean_loss, p_bad_good=0.25):
    """A Gilbert–Elliott link that loses everything in its bad state, bad spells of 1/p_bad_good samples
    on average, in the bad state a share mean_loss of the time: π = p_gb / (p_gb + p_bg)."""
    p_good_bad = mean_loss * p_bad_good / (1.0 - mean_loss)
    return f"p_good_bad={p_good_bad:.6g},p_bad_good={p_bad_good},loss_bad=1"


CONDITIONS = [
    ("lossless", ""),
    ("loss 10 %", "loss=0.1"),
    ("loss 30 %", "loss=0.3"),
    ("loss 50 %", "loss=0.5"),
    ("bursts 10 %", bursty(0.1)),
    ("bursts 30 %", bursty(0.3)),
    ("bursts 50 %", bursty(0.5)),
    ("latency 50 ms", "latency=0.05,jitter=0.01"),
    ("latency 100 ms", "latency=0.1,jitter=0.02"),
    ("latency 200 ms", "latency=0.2,jitter=0.04"),
]


def longest_without_leader(robots_csv, dt):
    """s: each follower's longest stretch in leader_lost (braking or held), the worst of them."""
    longest = {}
    current = {}
    with open(robots_csv, newline="") as f:
        for row in csv.DictReader(f):
            robot = row["robot"]
            current[robot] = current.get(robot, 0) + 1 if row["status"] == "leader_lost" else 0
            longest[robot] = max(longest.get(robot, 0), current[robot])
    return max(longest.values(), default=0) * dt


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--formation", default="build-dev/formation")
    parser.add_argument("--scenario", default="")
    parser.add_argument("--rate", type=float, default=1.0)
    parser.add_argument("--domain", type=int, default=150 + os.getpid() % 50)
    parser.add_argument("--only", default="", help="comma-separated condition names, e.g. 'lossless,loss 30 %%'")
    parser.add_argument("--seed", type=int, default=26)
    args = parser.parse_args()
    only = {name.strip() for name in args.only.split(",") if name.strip()}
    print(f"formation launch --rate {args.rate:g} of {args.scenario or 'the default scenario'}, seed {args.seed}")
    print("| link | `--link` | formation RMS (m) | ×lossless | followers' worst tracking error (m) "
          "| longest without leader (s) | real-time factor |")
    print("|---|---|---|---|---|---|---|")
    lossless = None
    with tempfile.TemporaryDirectory(prefix="formation-lossy-") as scratch:
        for i, (name, spec) in enumerate(CONDITIONS):
            if only and name not in only:
                continue
            out = os.path.join(scratch, f"run{i}")
            command = [args.formation, "launch"] + ([args.scenario] if args.scenario else [])
            command += ["--out", out, "--no-report", "--rate", f"{args.rate:g}", "--domain", str(args.domain)]
            if spec:
                command += ["--link", f"{spec},seed={args.seed}"]
            done = subprocess.run(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
            if done.returncode != 0:
                print(f"| {name} | `{spec}` | launch failed ({done.returncode}): {done.stderr.strip()[-200:]} |||||")
                continue
            with open(os.path.join(out, "summary.json")) as f:
                summary = json.load(f)
            with open(os.path.join(out, "dds.json")) as f:
                dds = json.load(f)
            rms = summary["formation_rms_error_m"]
            if name == "lossless":
                lossless = rms
            names = [r["name"] for r in summary["robots"]]
            worst = max(r["position_max_m"] for r in summary["robots"] if r["name"] != names[0])
            dt = summary["duration_s"] / max(1, dds["steps"] - 1)
            held = longest_without_leader(os.path.join(out, "robots.csv"), dt)
            factor = dds["real_time_factor"]
            ratio = f"{rms / lossless:.2f}" if lossless else "–"
            print(f"| {name} | `{spec or 'off'}` | {rms:.4f} | {ratio} | {worst:.3f} | {held:.2f} | {factor:.3f} |",
                  flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
