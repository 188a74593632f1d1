#!/usr/bin/env python3
"""docs/outputs.md names every key the command writes: each key of plan.json and summary.json (at any
depth) and each column of plan.csv and robots.csv, from a run of the default scenario with a push, an
obstacle and an arena (so that the faults' and the obstacles' keys are there), must appear in code spans
of the page.

Usage: check_outputs_doc.py FORMATION_EXE docs/outputs.md WORK_DIR"""
import csv
import json
import pathlib
import re
import shutil
import subprocess
import sys

from doc_check import verdict

SCENARIO = ("faults:\n  pushes:\n    - {robot: left, time: 60.0, dx: 0.0, dy: 1.0}\n"
            "obstacles:\n  - {circle: {x: 50.0, y: 30.0, radius: 2.0}, name: rock}\n"
            "arena: {min: [-30.0, -80.0], max: [130.0, 70.0]}\n")


def keys(value):
    if isinstance(value, dict):
        for key, item in value.items():
            yield key
            yield from keys(item)
    elif isinstance(value, list):
        for item in value:
            yield from keys(item)


def main():
    formation, page, work = sys.argv[1], pathlib.Path(sys.argv[2]), pathlib.Path(sys.argv[3])
    shutil.rmtree(work, ignore_errors=True)
    work.mkdir(parents=True)
    (work / "push.yaml").write_text(SCENARIO)
    subprocess.run([formation, "run", str(work / "push.yaml"), "--out", str(work / "out"), "--no-report"],
                   check=True, stdout=subprocess.DEVNULL)
    named = set()
    prose = re.sub(r"^```.*?^```$", "", page.read_text(), flags=re.S | re.M)
    for span in re.findall(r"`([^`]+)`", prose):
        named.update(re.findall(r"\w+", span))
    written = {}
    for name in ("plan.json", "summary.json"):
        for key in keys(json.loads((work / "out" / name).read_text())):
            written.setdefault(key, name)
    for name in ("plan.csv", "robots.csv"):
        with open(work / "out" / name, newline="") as file:
            for column in next(csv.reader(file)):
                written.setdefault(column, name)
    missing = sorted(f"{key} ({name})" for key, name in written.items() if key not in named)
    return verdict([f"{page} does not name {key}" for key in missing],
                   f"{page} names all {len(written)} keys and columns of plan.json, summary.json, plan.csv, robots.csv")


if __name__ == "__main__":
    sys.exit(main())
