#!/usr/bin/env bash
# seed_rms.sh FORMATION [SEEDS]: the default scenario's formation RMS error (summary.json,
# formation_rms_error_m) for sim.seed = 1..SEEDS (default 20), one line per seed, then their mean.
# docs/speed.md compares the mean before and after a change of the random generators.
set -euo pipefail
formation=$(realpath "$1"); seeds=${2:-20}
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT
for ((seed = 1; seed <= seeds; ++seed)); do
  printf 'sim:\n  seed: %d\n' "$seed" > "$work/s.yaml"
  "$formation" run "$work/s.yaml" --out "$work/run" --no-report --threads 1 > /dev/null
  python3 -c "import json,sys; print($seed, json.load(open(sys.argv[1]))['formation_rms_error_m'])" "$work/run/summary.json"
done | tee "$work/rms.txt"
python3 -c "import sys; v=[float(l.split()[1]) for l in open(sys.argv[1])]; print('mean', sum(v)/len(v))" "$work/rms.txt"
