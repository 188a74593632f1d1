#!/usr/bin/env bash
# The output folder from the outside: --out always holds one complete set of files
# or is left as it was. A plan into a folder that held a run leaves only the plan's files; a write that
# fails half-way leaves the old folder intact and no temporary folder; dangerous or foreign targets are
# refused before any computing, with exit 1, a message naming the path and nothing written. Also the
# DDS domain check of `formation launch` and `formation node` (ports above 65535), when built with DDS.
# Usage: test_outputs_cli.sh PATH/TO/formation
set -uo pipefail

# shellcheck source=common.sh
source "$(dirname "$0")/common.sh"
cd - >/dev/null || exit 1  # back out of $work: refusing --out at the working folder is tested on its own

# The files of a folder, hidden ones too, one per line.
listing() { (cd "$1" && find . -mindepth 1 | sed 's|^\./||' | sort); }
# Temporary or set-aside folders left next to an output folder.
leftovers() { find "$1" -maxdepth 1 -name '.*.tmp-*' -o -maxdepth 1 -name '.*.old-*'; }

# expect_refusal NAME MESSAGE COMMAND...: exit 1, MESSAGE on stderr, nothing on stdout (nothing computed).
expect_refusal() {
  local name=$1 message=$2
  shift 2
  local rc=0
  "$@" >"$work/$name.out" 2>"$work/$name.err" || rc=$?
  (( rc == 1 )) || fail "$name: exit $rc, expected 1"
  grep -qF -- "$message" "$work/$name.err" || { fail "$name: no '$message' in the error"; cat "$work/$name.err"; }
  [[ -s "$work/$name.out" ]] && { fail "$name: printed a summary, so it computed before refusing"; cat "$work/$name.out"; }
  return 0
}

cat >"$work/short.yaml" <<'EOF'
leader:
  goal: {x: 20, y: 5, heading_deg: 30}
sim:
  dt: 0.1
  duration: 30
EOF

# --- a plan into a run's folder leaves only the plan's files ---------------------------------------
"$formation" run "$work/short.yaml" --out "$work/out" --no-report >"$work/run.log" 2>&1 || { fail "run exited $?"; cat "$work/run.log"; }
expected_run=$'.formation-output\nplan.csv\nplan.json\nrobots.csv\nsummary.json'
[[ "$(listing "$work/out")" == "$expected_run" ]] || fail "run wrote: $(listing "$work/out" | tr '\n' ' ')"
"$formation" plan "$work/short.yaml" --out "$work/out" --no-report >"$work/plan.log" 2>&1 || { fail "plan exited $?"; cat "$work/plan.log"; }
expected_plan=$'.formation-output\nplan.csv\nplan.json'
[[ "$(listing "$work/out")" == "$expected_plan" ]] ||
  fail "after a plan into the run's folder it holds: $(listing "$work/out" | tr '\n' ' ')"
[[ -z "$(leftovers "$work")" ]] || fail "left behind: $(leftovers "$work")"
# And a run into it again replaces the plan's set by the run's.
"$formation" run "$work/short.yaml" --out "$work/out" --no-report >/dev/null 2>&1 || fail "the second run exited $?"
[[ "$(listing "$work/out")" == "$expected_run" ]] || fail "the second run left: $(listing "$work/out" | tr '\n' ' ')"

# summary.json and plan.json hold no null, and no NaN or infinity.
for file in summary.json plan.json; do
  grep -qE 'null|NaN|Infinity' "$work/out/$file" && fail "$file holds null, NaN or Infinity"
done

# --- a write that fails half-way leaves the old folder as it was and no temporary folder -------------
# As root no folder is read-only, so the write is made to fail with a file size limit (EFBIG; the
# signal the kernel would send is ignored): plan.json fits, plan.csv does not.
cp -a "$work/out" "$work/before"
rc=0
bash -c 'trap "" XFSZ; ulimit -f 8; exec "$@"' _ "$formation" plan "$work/short.yaml" --out "$work/out" --no-report \
  >"$work/efbig.log" 2>&1 || rc=$?
(( rc == 1 )) || { fail "a failed write exited $rc, expected 1"; cat "$work/efbig.log"; }
grep -qF "$work/out/plan.csv" "$work/efbig.log" || { fail "the failed write does not name the file"; cat "$work/efbig.log"; }
diff -r "$work/before" "$work/out" >/dev/null || fail "a failed write changed the old folder"
[[ -z "$(leftovers "$work")" ]] || fail "a failed write left behind: $(leftovers "$work")"

# The parent is a regular file: refused before computing, nothing created, the file untouched.
echo "a file" >"$work/afile"
expect_refusal parent_file "--out $work/afile/out: cannot be created: $work/afile is not a folder" \
  "$formation" plan "$work/short.yaml" --out "$work/afile/out"
[[ "$(cat "$work/afile")" == "a file" ]] || fail "the parent file was changed"
[[ -z "$(leftovers "$work")" ]] || fail "left behind: $(leftovers "$work")"

# --- dangerous and foreign targets are refused before any computing --------------------------------
expect_refusal root "--out /: is the root folder" "$formation" plan "$work/short.yaml" --out /
expect_refusal root_run "--out /: is the root folder" "$formation" run "$work/short.yaml" --out /

mkdir -p "$work/examples"
cp "$work/short.yaml" "$work/examples/short.yaml"
expect_refusal scenario_folder "--out $work/examples: is the folder of the scenario file $work/examples/short.yaml" \
  "$formation" plan "$work/examples/short.yaml" --out "$work/examples"
expect_refusal scenario_ancestor "holds the scenario file $work/examples/short.yaml" \
  "$formation" run "$work/examples/short.yaml" --out "$work"
[[ "$(listing "$work/examples")" == "short.yaml" ]] || fail "the scenario's folder was changed"

mkdir -p "$work/thesis"
echo "precious" >"$work/thesis/chapter1.tex"
expect_refusal foreign "--out $work/thesis: holds files that are not a formation output (it has no .formation-output marker); choose an empty or new folder" \
  "$formation" plan "$work/short.yaml" --out "$work/thesis"
[[ "$(listing "$work/thesis")" == "chapter1.tex" && "$(cat "$work/thesis/chapter1.tex")" == "precious" ]] ||
  fail "a refused foreign folder was changed"

expect_refusal not_a_folder "--out $work/afile: exists and is not a folder" "$formation" plan "$work/short.yaml" --out "$work/afile"
mkdir -p "$work/cwd/inner"
expect_refusal working_folder "--out .: is the working folder" bash -c 'cd "$1/cwd" && exec "$2" plan --out .' _ "$work" "$formation"
expect_refusal working_ancestor "--out ..: holds the working folder" \
  bash -c 'cd "$1/cwd/inner" && exec "$2" plan --out ..' _ "$work" "$formation"
if [[ -n "${HOME:-}" && -d "$HOME" ]]; then
  expect_refusal home "--out $HOME: is a home folder" "$formation" plan "$work/short.yaml" --out "$HOME"
fi

# An empty folder and a new one (with new parents) are fine.
mkdir -p "$work/empty"
"$formation" plan "$work/short.yaml" --out "$work/empty" --no-report >/dev/null 2>&1 || fail "a plan into an empty folder failed"
[[ "$(listing "$work/empty")" == "$expected_plan" ]] || fail "the empty folder holds: $(listing "$work/empty" | tr '\n' ' ')"
"$formation" plan "$work/short.yaml" --out "$work/new/deeper/out" --no-report >/dev/null 2>&1 || fail "a plan into a new folder failed"
[[ -f "$work/new/deeper/out/plan.json" ]] || fail "the new folder was not created"

# --- output.rate and output.robots thin the CSV rows; the summary stays whole; threads change nothing --
cat >"$work/thin.yaml" <<'EOF'
leader:
  goal: {x: 20, y: 5, heading_deg: 30}
sim:
  dt: 0.1
  duration: 30
output:
  rate: 2
  robots: [leader, right]
EOF
"$formation" run "$work/thin.yaml" --out "$work/thin" --no-report --threads 1 >/dev/null 2>&1 || fail "the thinned run exited $?"
# 30 s at 2 Hz: t = 0, 0.5, ..., 30 (61 rows) for two robots, plus the header.
[[ $(wc -l <"$work/thin/robots.csv") -eq 123 ]] || fail "robots.csv has $(wc -l <"$work/thin/robots.csv") lines, not 123"
[[ -z "$(cut -d, -f2 "$work/thin/robots.csv" | tail -n +2 | sort -u | grep -vx -e leader -e right)" ]] ||
  fail "robots.csv holds a robot output.robots does not name"
grep -q '"name": "left"' "$work/thin/summary.json" || fail "the summary lost the robot the rows leave out"
"$formation" run "$work/thin.yaml" --out "$work/thin2" --no-report --threads 2 >/dev/null 2>&1 || fail "the 2-thread run exited $?"
cmp -s "$work/thin/robots.csv" "$work/thin2/robots.csv" || fail "robots.csv differs between 1 and 2 threads"
cmp -s "$work/thin/summary.json" "$work/thin2/summary.json" || fail "summary.json differs between 1 and 2 threads"
printf 'output:\n  robots: [leader, nobody]\n' >"$work/unknown.yaml"
expect_refusal unknown_robot "output.robots[1]: nobody is not a robot of the formation" \
  "$formation" plan "$work/unknown.yaml" --out "$work/unknown-out"
[[ -e "$work/unknown-out" ]] && fail "a refused output.robots created its output folder"
# A bad option is a usage error (CLI11's exit status), before any work.
"$formation" run "$work/thin.yaml" --out "$work/t" --threads -1 >"$work/threads.out" 2>"$work/threads.err" &&
  fail "--threads -1 was accepted"
grep -qF -- "--threads" "$work/threads.err" || fail "the refusal of --threads -1 does not name the option"
[[ -e "$work/t" ]] && fail "a refused --threads created its output folder"

# --- DDS: a domain whose ports pass 65535 is refused ---------------------------------------------
if "$formation" launch --help >/dev/null 2>&1; then
  # config/cyclonedds-loopback.xml: MaxAutoParticipantIndex 100, so 7400 + 250*231 + 11 + 2*100 = 65361 fits
  # and domain 232 needs 65611.
  expect_refusal launch_domain "--domain 232: domain 232 needs UDP port 65611" \
    env -u CYCLONEDDS_URI "$formation" launch "$work/short.yaml" --out "$work/dds-out" --domain 232
  grep -qF "the largest domain that fits is 231" "$work/launch_domain.err" || fail "the refusal does not give the largest domain"
  [[ -e "$work/dds-out" ]] && fail "a refused launch created its output folder"
  expect_refusal launch_ros_domain "ROS_DOMAIN_ID=240: domain 240 needs UDP port" \
    env -u CYCLONEDDS_URI ROS_DOMAIN_ID=240 "$formation" launch "$work/short.yaml" --out "$work/dds-out"
  # A node uses CYCLONEDDS_URI: the shipped file, or Cyclone DDS's defaults (MaxAutoParticipantIndex 9,
  # so 232 fits and 233 does not) for a file that cannot be read.
  config=$(cd "$(dirname "$0")/../../config" && pwd)/cyclonedds-loopback.xml
  expect_refusal node_domain "--domain 232: domain 232 needs UDP port 65611" \
    env CYCLONEDDS_URI="file://$config" "$formation" node leader "$work/short.yaml" --domain 232
  expect_refusal node_default_ports "ROS_DOMAIN_ID=233: domain 233 needs UDP port 65679" \
    env CYCLONEDDS_URI=file:///nonexistent.xml ROS_DOMAIN_ID=233 "$formation" node follower --robot left
  grep -qF "the largest domain that fits is 232" "$work/node_default_ports.err" || fail "the defaults' largest domain is not 232"
  expect_refusal launch_out "--out /: is the root folder" "$formation" launch "$work/short.yaml" --out /
fi

[[ $status -eq 0 ]] && echo "PASS: output folders are replaced whole or left as they were; dangerous ones are refused"
exit $status
