#!/usr/bin/env bash
# `formation run --record` of the default scenario and `formation launch --record` of its first 30 s,
# read back by the independent npm reader (check_mcap.mjs): every message of the run, at least 99.9 %
# of the launch's, the same topics and types and stamps, values exact against robots.csv; and the
# refusals of an unwritable file, of a recording over the budget, of the scenario, a FIFO, a folder and a
# file inside --out, before any work; no temporary file left behind.
#   test_record.sh FORMATION NODE CHECK_MCAP_MJS WORKDIR
set -euo pipefail
formation=$1 node=$2 check=$3 work=$4
here=$(dirname "$0")
rm -rf "$work"
mkdir -p "$work"

"$formation" run --record "$work/run.mcap" -o "$work/run" --no-report > "$work/run.log"
grep -q "^recorded [0-9]* messages into $work/run.mcap" "$work/run.log"
"$node" "$check" "$work/run.mcap" "$work/run/robots.csv" > "$work/run.json"

# Domains 230-231: above the other DDS tests' and the highest the shipped configuration allows (see test_recording.cpp).
domain=$((230 + $$ % 2))
"$formation" launch "$here/first_30s.yaml" --record "$work/launch.mcap" -o "$work/launch" --no-report \
  --domain "$domain" > "$work/launch.log"
"$node" "$check" "$work/launch.mcap" "$work/launch/robots.csv" --launch --same-as "$work/run.mcap" > "$work/launch.json"

# shellcheck source=expect_error.sh
source "$here/expect_error.sh"
expect_error "error: --record /nonexistent-dir/run.mcap: cannot be created: /nonexistent-dir is not a folder" \
  "$formation" run --record /nonexistent-dir/run.mcap -o "$work/refused" --no-report
expect_error "error: --record /nonexistent-dir/run.mcap: cannot be created: /nonexistent-dir is not a folder" \
  "$formation" launch --record /nonexistent-dir/run.mcap -o "$work/refused" --no-report --domain "$domain"
grep -q "started" "$work/out.txt" && { echo "launch started processes before refusing" >&2; exit 1; }
# Three robots: 19 messages a step (a leader_state every step, the default) and 3 more a ranging step.
printf 'sim:\n  dt: 0.001\n  duration: 2000.0\n' > "$work/long.yaml"
expect_error "--record: the run would record 38060025 messages, more than the limit of 20000000" \
  "$formation" run "$work/long.yaml" --max-samples 1e12 --record "$work/long.mcap" -o "$work/refused" --no-report
[[ ! -e $work/long.mcap && ! -e $work/refused ]]

# A recording inside the all-or-nothing rule, checked before any work (each refusal must come before
# planning: the commands print nothing on the standard output), and no temporary file left behind.
cp "$here/first_30s.yaml" "$work/s.yaml"
before=$(sha256sum "$work/s.yaml")
mkfifo "$work/fifo.mcap"
mkdir -p "$work/folder.mcap"
for command in run launch; do
  extra=()
  [[ $command == launch ]] && extra=(--domain "$domain")
  expect_error "error: --record $work/s.yaml: is the scenario file" \
    "$formation" "$command" "$work/s.yaml" --record "$work/s.yaml" -o "$work/refused" --no-report "${extra[@]}"
  expect_error "error: --record $work/run/inside.mcap: is inside the output folder --out $work/run, which the run replaces whole" \
    "$formation" "$command" "$work/s.yaml" --record "$work/run/inside.mcap" -o "$work/run" --no-report "${extra[@]}"
  expect_error "error: --record $work/same: is the output folder --out $work/same" \
    "$formation" "$command" "$work/s.yaml" --record "$work/same" -o "$work/same" --no-report "${extra[@]}"
  expect_error "error: --record $work/fifo.mcap: is not a regular file; name a .mcap file" \
    timeout 20 "$formation" "$command" "$work/s.yaml" --record "$work/fifo.mcap" -o "$work/refused" --no-report "${extra[@]}"
  expect_error "error: --record $work/folder.mcap: is a folder; name a .mcap file" \
    "$formation" "$command" "$work/s.yaml" --record "$work/folder.mcap" -o "$work/refused" --no-report "${extra[@]}"
  [[ ! -s $work/out.txt ]] || { echo "$command worked before refusing --record:" >&2; cat "$work/out.txt" >&2; exit 1; }
done
[[ "$(sha256sum "$work/s.yaml")" == "$before" && ! -e $work/refused && ! -e $work/same ]]
[[ -f $work/run/robots.csv && ! -e $work/run/inside.mcap ]]
leftovers=$(find "$work" -maxdepth 2 -name '.*.tmp-*')
[[ -z $leftovers ]] || { echo "temporary files left behind: $leftovers" >&2; exit 1; }
# The recordings hold what the robots measured: `localize --recording` of each robot gives the run's
# estimates, to estimate.csv's 10 digits (dds/tests/test_recording.cpp checks the bits).
for robot in leader right; do
  "$formation" localize --recording "$work/run.mcap" --robot "$robot" -o "$work/replay-$robot" --no-report \
    > "$work/replay.log"
  grep -q "^localized [0-9]* ranges of $robot with odometry" "$work/replay.log"
  awk -F, -v robot="$robot" '
    function differ(a, b) { return (a > b ? a - b : b - a) > 1e-9 * (b > 1 || b < -1 ? (b > 0 ? b : -b) : 1) }
    NR == FNR { if (FNR > 1) { t = sprintf("%.10g", $1); x[t] = $2; y[t] = $3; heading[t] = $4 } next }
    FNR == 1 { for (i = 1; i <= NF; ++i) column[$i] = i; next }
    $column["robot"] == robot {
      t = sprintf("%.10g", $column["t"])
      if (!(t in x)) next
      ++compared
      if (differ(x[t], $column["x_est"]) || differ(y[t], $column["y_est"]) || differ(heading[t], $column["heading_est"])) {
        print robot " at t = " t ": replay " x[t] ", " y[t] ", " heading[t] ", run " $column["x_est"] ", " \
          $column["y_est"] ", " $column["heading_est"] > "/dev/stderr"
        bad = 1
      }
    }
    END { if (compared < 1000) print robot ": only " compared " estimates compared" > "/dev/stderr"; exit (bad || compared < 1000) }
  ' "$work/replay-$robot/estimate.csv" "$work/run/robots.csv"
done
expect_error "error: $work/run.mcap: no robot nobody in the recording (it holds leader, left, right)" \
  "$formation" localize --recording "$work/run.mcap" --robot nobody -o "$work/refused"
head -c 1000 "$work/run.mcap" > "$work/cut.mcap"
expect_error "error: $work/cut.mcap: offset " "$formation" localize --recording "$work/cut.mcap" -o "$work/refused"
[[ ! -e $work/refused ]]

echo "test_record: run and launch recordings checked"
