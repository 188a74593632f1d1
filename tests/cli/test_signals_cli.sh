#!/usr/bin/env bash
# The signals a terminal or a supervisor sends stop a command mid-work without leftovers: SIGINT,
# SIGTERM and SIGHUP to `formation run` (mid-simulation) and `formation launch` (mid-run) end it with
# 128 + the signal, no output folder, no staging folder and no process left (a recording's temporary
# file is checked in tests/record/test_record.sh); a file size limit (SIGXFSZ) is a write error (exit 1),
# not a death; --threads beyond the processors runs.
# Usage: test_signals_cli.sh PATH/TO/formation
set -uo pipefail

# shellcheck source=common.sh
source "$(dirname "$0")/common.sh"

# A run long enough to be stopped mid-simulation on any machine: 10 robots for 20,000 simulated seconds.
cat >long.yaml <<'YAML'
formation: {shape: column, count: 9}
sim: {dt: 0.01, duration: 20000.0}
output: {rate: 0.1}
YAML

# wait_for GLOB SECONDS: until a path matching GLOB exists.
wait_for() {
  local deadline=$((SECONDS + $2))
  while ((SECONDS < deadline)); do
    compgen -G "$1" >/dev/null && return 0
    sleep 0.1
  done
  return 1
}

leftovers() { find "$work" -mindepth 1 -maxdepth 1 -name '.*' -printf '%f\n'; }

signal_number() { kill -l "$1"; }

for signal in INT TERM HUP; do
  "$formation" run long.yaml --allow-infeasible --out out --no-report >run.log 2>&1 &
  pid=$!
  # Mid-simulation: the stage exists and robots.csv is being streamed into it.
  if ! wait_for ".out.tmp-*/robots.csv*" 300; then
    fail "run never started simulating"
    kill -KILL "$pid" 2>/dev/null
    wait "$pid" 2>/dev/null
    continue
  fi
  sleep 0.3
  kill -"$signal" "$pid"
  rc=0
  wait "$pid" || rc=$?
  expected=$((128 + $(signal_number "$signal")))
  ((rc == expected)) || fail "run stopped by SIG$signal exited $rc, expected $expected: $(tail -2 run.log)"
  grep -q "formation: stopped by SIG$signal; no files written" run.log || fail "run: no message for SIG$signal: $(tail -2 run.log)"
  [[ -e out ]] && fail "run stopped by SIG$signal left out/"
  [[ -z $(leftovers) ]] || fail "run stopped by SIG$signal left $(leftovers | tr '\n' ' ')"
done

# A file size limit: the write fails with EFBIG (SIGXFSZ is ignored), the command says so and exits 1.
rc=0
(ulimit -f 64 && exec "$formation" run long.yaml --allow-infeasible --out out --no-report >xfsz.log 2>&1) || rc=$?
((rc == 1)) || fail "run past the file size limit exited $rc, expected 1: $(tail -2 xfsz.log)"
grep -q "^error: .*write failed" xfsz.log || fail "run past the file size limit: $(tail -2 xfsz.log)"
[[ -e out || -n $(leftovers) ]] && fail "run past the file size limit left out/ or $(leftovers | tr '\n' ' ')"

# More threads than processors: capped, and the same bytes as one thread.
cat >grid.yaml <<'YAML'
formation: {shape: grid, count: 99, columns: 10}
sim: {dt: 0.1, duration: 5.0}
YAML
"$formation" run grid.yaml --allow-infeasible --out many --threads 1024 --no-report >/dev/null 2>&1 || fail "--threads 1024 failed"
"$formation" run grid.yaml --allow-infeasible --out one --threads 1 --no-report >/dev/null 2>&1 || fail "--threads 1 failed"
cmp -s many/robots.csv one/robots.csv || fail "--threads 1024 and --threads 1 differ"
rm -rf many one

# launch: each signal mid-run stops every process, and nothing is left.
if "$formation" launch --help >/dev/null 2>&1 && [[ -n ${FORMATION_TEST_DOMAIN:-} ]]; then
  cat >launch.yaml <<'YAML'
sim: {dt: 0.1, duration: 600.0}
YAML
  for signal in INT TERM HUP; do
    "$formation" launch launch.yaml --out lout --record launch.mcap --no-report --rate 20 \
      --domain "$FORMATION_TEST_DOMAIN" >launch.log 2>&1 &
    pid=$!
    if ! wait_for ".lout.tmp-*/logs" 60 || ! grep -q "robots and the world" launch.log; then
      sleep 3
    fi
    sleep 3
    kill -"$signal" "$pid"
    rc=0
    wait "$pid" || rc=$?
    ((rc != 0)) || fail "launch stopped by SIG$signal exited 0"
    grep -q "interrupted" launch.log || fail "launch: no word of SIG$signal: $(tail -3 launch.log)"
    [[ -e lout || -e launch.mcap ]] && fail "launch stopped by SIG$signal left lout/ or launch.mcap"
    [[ -z $(leftovers) ]] || fail "launch stopped by SIG$signal left $(leftovers | tr '\n' ' ')"
    children=$(pgrep -f "node .*--domain $FORMATION_TEST_DOMAIN " || true)
    [[ -z $children ]] || fail "launch stopped by SIG$signal left processes $children"
  done
fi

((status == 0)) && echo "PASS: signals and resource limits leave nothing behind"
exit $status
