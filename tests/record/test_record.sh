#!/usr/bin/env bash
# `formation run --record` of the default scenario and `formation launch --record` of its first 30 s,
# read back by the independent npm reader (check_mcap.mjs): every message of the run, at least 99.9 %
# of the launch's, the same topics and types and stamps, values exact against robots.csv; and the
# refusals of an unwritable file and of a recording over the budget.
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
expect_error "error: default scenario: --record: cannot create /nonexistent-dir/run.mcap" \
  "$formation" run --record /nonexistent-dir/run.mcap -o "$work/refused" --no-report
expect_error "error: default scenario: --record: cannot create /nonexistent-dir/run.mcap" \
  "$formation" launch --record /nonexistent-dir/run.mcap -o "$work/refused" --no-report --domain "$domain"
grep -q "started" "$work/out.txt" && { echo "launch started processes before refusing" >&2; exit 1; }
printf 'sim:\n  dt: 0.001\n  duration: 2000.0\n' > "$work/long.yaml"
expect_error "--record: the run would record 32120025 messages, more than the limit of 20000000" \
  "$formation" run "$work/long.yaml" --max-samples 1e12 --record "$work/long.mcap" -o "$work/refused" --no-report
[[ ! -e $work/long.mcap && ! -e $work/refused ]]
echo "test_record: run and launch recordings checked"
