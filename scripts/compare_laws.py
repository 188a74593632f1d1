#!/usr/bin/env python3
"""Compares the tracking laws on the same runs: every example and the default scenario, each with
control.law kanayama, pure_pursuit and regulated_pure_pursuit and with the paper's open loop
(control.mode: open_loop), over several seeds, each run with a push of its first follower. Tabulates
tracking RMSE, formation RMS error, the largest wheel speed, the push's recovery time and the cost per
robot-step (docs/tracking-laws.md holds the table and what it says).

Every number but the cost comes from summary.json and robots.csv, so it reproduces from the seeds. The
cost is the CPU time of the whole `formation run` on one thread (planning, motors, UWB, filters, the law,
metrics, files) per robot-step; bench/bench_laws measures the laws alone. --check-deterministic runs
everything twice and fails unless all but the cost is identical.

Usage: compare_laws.py --formation build/formation [--scenarios default examples/fig6_hermite.yaml ...]
                       [--seeds 1 2 3] [--work DIR] [--markdown FILE] [--json FILE] [--check-deterministic]"""
import argparse
import copy
import csv
import json
import math
import pathlib
import resource
import shutil
import subprocess
import sys
import tempfile

import yaml

LAWS = ["kanayama", "pure_pursuit", "regulated_pure_pursuit", "open_loop"]
REPO = pathlib.Path(__file__).resolve().parent.parent
PUSH_FRACTION = 0.3  # the push comes at this fraction of the plan's duration (or a shorter sim.duration)
PUSH_DY = 1.0  # m sideways, as the default scenario's documented push


def scenario_text(path):
    return {} if path == "default" else (yaml.safe_load(pathlib.Path(path).read_text()) or {})


def plan_info(formation, scenario, work):
    """The plan's robots and duration, from `formation plan`."""
    work.mkdir(parents=True, exist_ok=True)
    file = work / "plan.yaml"
    file.write_text(yaml.safe_dump(scenario))
    out = work / "plan"
    subprocess.run([formation, "plan", str(file), "--out", str(out)], check=True, stdout=subprocess.DEVNULL)
    plan = json.loads((out / "plan.json").read_text())
    return [r["name"] for r in plan["robots"]], plan["profile"]["duration_s"]


def with_law(scenario, law, seed, push):
    s = copy.deepcopy(scenario)
    control = s.setdefault("control", {})
    if law == "open_loop":
        control["mode"] = "open_loop"
    else:
        control["mode"] = "closed_loop"
        control["law"] = law
    s.setdefault("sim", {})["seed"] = seed
    s.setdefault("faults", {})["pushes"] = [push]
    return s


def largest_wheel_speed(robots_csv):
    with open(robots_csv, newline="") as file:
        return max(max(abs(float(row["v_left"])), abs(float(row["v_right"]))) for row in csv.DictReader(file))


def run_once(formation, scenario, work):
    work.mkdir(parents=True, exist_ok=True)
    file = work / "scenario.yaml"
    file.write_text(yaml.safe_dump(scenario))
    out = work / "out"
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    subprocess.run([formation, "run", str(file), "--out", str(out), "--no-report", "--threads", "1"], check=True,
                   stdout=subprocess.DEVNULL)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    seconds = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    summary = json.loads((out / "summary.json").read_text())
    rmse = [r["position_rmse_m"] for r in summary["robots"]]
    push = next(f for f in summary["faults"] if f["kind"] == "push")
    steps = summary["duration_s"] / scenario.get("sim", {}).get("dt", 0.01) + 1
    return {
        "tracking_rmse_m": math.sqrt(sum(e * e for e in rmse) / len(rmse)),
        "formation_rms_m": summary["formation_rms_error_m"],
        "max_wheel_speed_mps": largest_wheel_speed(out / "robots.csv"),
        "recovery_s": push.get("recovery_time_s"),
        "cost_us_per_robot_step": 1e6 * seconds / (steps * len(summary["robots"])),
    }


def compare(formation, scenarios, seeds, work):
    """{scenario: {law: {metric: mean over seeds}}}, the recovery's worst seed (None: never recovered)."""
    table = {}
    for path in scenarios:
        name = "default" if path == "default" else pathlib.Path(path).stem
        base = scenario_text(path)
        robots, duration = plan_info(formation, base, work / name)
        duration = min(duration, base.get("sim", {}).get("duration", duration))
        push = {"robot": robots[1] if len(robots) > 1 else robots[0], "time": round(PUSH_FRACTION * duration, 2),
                "dx": 0.0, "dy": PUSH_DY}
        table[name] = {}
        for law in LAWS:
            runs = [run_once(formation, with_law(base, law, seed, push), work / name / f"{law}-{seed}") for seed in seeds]
            recoveries = [r["recovery_s"] for r in runs]
            row = {k: sum(r[k] for r in runs) / len(runs) for k in runs[0] if k != "recovery_s"}
            row["max_wheel_speed_mps"] = max(r["max_wheel_speed_mps"] for r in runs)
            row["recovery_s"] = None if None in recoveries else max(recoveries)
            row["pushed"] = push["robot"]
            table[name][law] = row
    return table


def markdown(table, seeds):
    lines = [f"Seeds {', '.join(map(str, seeds))}; each run pushes its first follower {PUSH_DY:g} m sideways at "
             f"{PUSH_FRACTION:g} of the plan's duration. Means over the seeds, except the largest wheel speed and "
             "the recovery (the worst seed; never: not back within 5 cm before the run ended).", "",
             "| scenario | law | tracking RMSE (m) | formation RMS (m) | max wheel speed (m/s) | push recovery (s) "
             "| cost (µs/robot-step) |", "|---|---|---|---|---|---|---|"]
    for name, laws in table.items():
        for law, row in laws.items():
            recovery = "never" if row["recovery_s"] is None else f"{row['recovery_s']:.2f}"
            lines.append(f"| {name} | {law} | {row['tracking_rmse_m']:.3f} | {row['formation_rms_m']:.3f} | "
                         f"{row['max_wheel_speed_mps']:.2f} | {recovery} | {row['cost_us_per_robot_step']:.2f} |")
    return "\n".join(lines) + "\n"


def deterministic_part(table):
    return {name: {law: {k: v for k, v in row.items() if k != "cost_us_per_robot_step"} for law, row in laws.items()}
            for name, laws in table.items()}


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--formation", required=True)
    parser.add_argument("--scenarios", nargs="+",
                        default=["default"] + sorted(str(p) for p in (REPO / "examples").glob("*.yaml")))
    parser.add_argument("--seeds", nargs="+", type=int, default=[1, 2, 3])
    parser.add_argument("--work")
    parser.add_argument("--markdown")
    parser.add_argument("--json")
    parser.add_argument("--check-deterministic", action="store_true")
    args = parser.parse_args()
    work = pathlib.Path(args.work) if args.work else pathlib.Path(tempfile.mkdtemp(prefix="compare-laws-"))
    shutil.rmtree(work, ignore_errors=True)
    table = compare(args.formation, args.scenarios, args.seeds, work / "first")
    if args.check_deterministic:
        again = compare(args.formation, args.scenarios, args.seeds, work / "second")
        if deterministic_part(again) != deterministic_part(table):
            print("FAIL: the same seeds gave different numbers", file=sys.stderr)
            return 1
    text = markdown(table, args.seeds)
    if args.markdown:
        pathlib.Path(args.markdown).write_text(text)
    if args.json:
        pathlib.Path(args.json).write_text(json.dumps(table, indent=2) + "\n")
    print(text, end="")
    if not args.work:
        shutil.rmtree(work, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
