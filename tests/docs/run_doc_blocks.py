#!/usr/bin/env python3
"""Runs the code examples of the documentation against the build, so that every example works as pasted.

Each Markdown file's fenced blocks tagged sh, bash or python run in order, as a reader would run them,
in one fresh folder per file that holds a link to the repository's examples/ (so `examples/...` paths
work): shell blocks with bash -e, the build's `formation` first on PATH; Python blocks with the build's
module first on PYTHONPATH. A block that must not run here (it installs packages, needs ROS 2, starts
DDS processes) is preceded by the line

    <!-- not run: REASON -->

and a marker without a reason is an error. Blocks of other languages (yaml, text, diagrams) are not run.

Usage: run_doc_blocks.py --formation EXE --source DIR --work DIR [--python EXE --python-path DIR] FILE.md...
Without --python, Python blocks are reported as not run (the module is not built)."""
import argparse
import os
import pathlib
import re
import shutil
import subprocess
import sys

FENCE = re.compile(r"^```\s*([\w+-]*)\s*$")
NOT_RUN = re.compile(r"^<!--\s*not run:(.*)-->\s*$")
SHELL = {"sh", "bash"}
TIMEOUT_S = 900


def blocks(path):
    """(line, language, code, reason not to run or None) of every fenced block of one file."""
    lines = path.read_text().splitlines()
    found, i = [], 0
    while i < len(lines):
        start = FENCE.match(lines[i])
        if not start:
            i += 1
            continue
        language, first = start.group(1).lower(), i
        i += 1
        body = []
        while i < len(lines) and not lines[i].startswith("```"):
            body.append(lines[i])
            i += 1
        if i == len(lines):
            raise SystemExit(f"{path}:{first + 1}: the block is never closed")
        i += 1
        previous = lines[first - 1] if first > 0 else ""
        marker = NOT_RUN.match(previous)
        reason = None
        if marker:
            reason = marker.group(1).strip()
            if not reason:
                raise SystemExit(f"{path}:{first}: 'not run' without a reason")
        elif "not run" in previous:
            raise SystemExit(f"{path}:{first}: write the marker as <!-- not run: REASON -->")
        found.append((first + 1, language, "\n".join(body) + "\n", reason))
    return found


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--formation", required=True)
    parser.add_argument("--source", required=True)
    parser.add_argument("--work", required=True)
    parser.add_argument("--python")
    parser.add_argument("--python-path")
    parser.add_argument("files", nargs="+")
    args = parser.parse_args()
    source = pathlib.Path(args.source).resolve()
    work = pathlib.Path(args.work).resolve()
    shutil.rmtree(work, ignore_errors=True)
    bin_dir = work / "bin"
    bin_dir.mkdir(parents=True)
    (bin_dir / "formation").symlink_to(pathlib.Path(args.formation).resolve())

    env = dict(os.environ)
    env["PATH"] = f"{bin_dir}{os.pathsep}{env.get('PATH', '')}"
    env["MPLBACKEND"] = "Agg"
    if args.python_path:
        env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(pathlib.Path(args.python_path).resolve()),
                                                          env.get("PYTHONPATH")]))

    ran, not_run, failures = 0, 0, []
    for name in args.files:
        path = pathlib.Path(name)
        page = path.resolve().relative_to(source) if path.resolve().is_relative_to(source) else path
        folder = work / str(page).replace("/", "_").removesuffix(".md")
        folder.mkdir()
        (folder / "examples").symlink_to(source / "examples")
        for line, language, code, reason in blocks(path):
            where = f"{page}:{line}"
            if language not in SHELL and language != "python":
                continue
            if reason is not None:
                print(f"not run  {where} ({language}): {reason}")
                not_run += 1
                continue
            if language == "python" and not args.python:
                print(f"not run  {where} (python): the Python module is not built")
                not_run += 1
                continue
            command = ["bash", "-e", "-o", "pipefail", "-c", code] if language in SHELL else [args.python, "-c", code]
            try:
                result = subprocess.run(command, cwd=folder, env=env, capture_output=True, text=True,
                                        timeout=TIMEOUT_S)
                status = result.returncode
                output = result.stdout + result.stderr
            except subprocess.TimeoutExpired as expired:
                status = f"timeout after {TIMEOUT_S} s"
                output = (expired.stdout or b"").decode() + (expired.stderr or b"").decode()
            if status != 0:
                tail = "\n".join(output.splitlines()[-30:])
                failures.append(f"{where} ({language}) exits {status}:\n{code}--- its output (last lines):\n{tail}")
                print(f"FAIL     {where} ({language})")
            else:
                print(f"ok       {where} ({language})")
                ran += 1
    for failure in failures:
        print("\nFAIL:", failure)
    print(f"\n{ran} blocks ran, {not_run} not run (marked or without the module), {len(failures)} failed")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
