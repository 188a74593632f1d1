#!/usr/bin/env bash
# `formation plan` and `formation scenario` from the outside: the files and their keys and columns, a
# refused scenario (file:line: key, exit status, no output directory), the default scenario's round
# trip and the help texts. Usage: test_plan_cli.sh PATH/TO/formation
set -uo pipefail

# shellcheck source=common.sh
source "$(dirname "$0")/common.sh"

# A scenario is kept short with sim.dt = 0.1 s (the largest step allowed) so that the test is fast
# under sanitizers; the path, the profile and the formation are the defaults.
cat >"$work/coarse.yaml" <<'EOF'
sim:
  dt: 0.1
EOF

# --- formation plan: the files, the JSON keys, the CSV columns --------------------------------------
rc=0
"$formation" plan "$work/coarse.yaml" --out "$work/out" --no-report >"$work/plan.log" 2>&1 || rc=$?
if (( rc != 0 )); then
  fail "formation plan on a valid scenario exited with $rc"
  cat "$work/plan.log"
fi
for file in plan.json plan.csv; do
  [[ -s "$work/out/$file" ]] || fail "formation plan did not write $file"
done
[[ -e "$work/out/report.html" ]] && fail "--no-report still wrote report.html"
grep -q "wrote .*plan.json" "$work/plan.log" || fail "the summary does not say which files were written"
grep -q "leader" "$work/plan.log" || fail "the summary does not list the leader"

python3 - "$work/out/plan.json" "$work/out/plan.csv" <<'EOF' || status=1
import csv, json, math, sys
plan = json.load(open(sys.argv[1]))
errors = []
def need(obj, keys, where):
    for key in keys:
        if key not in obj:
            errors.append(f"plan.json: {where} has no '{key}'")
need(plan, ["path", "profile", "samples", "dt_s", "feasible", "robots"], "the top level")
need(plan.get("path", {}), ["kind", "length_m", "coefficients"], "path")
need(plan.get("profile", {}), ["kind", "accel_time_s", "cruise_end_s", "duration_s", "peak_speed_mps", "max_accel_mps2"], "profile")
robots = plan.get("robots", [])
names = [r.get("name") for r in robots]
if names != ["leader", "left", "right"]:
    errors.append(f"plan.json: robots are {names}, expected leader, left, right")
for robot in robots:
    need(robot, ["name", "offset", "max_speed_mps", "max_wheel_speed_mps", "feasible", "violations"], f"robot {robot.get('name')}")
if plan.get("path", {}).get("kind") != "cubic":
    errors.append("plan.json: the default path is not the cubic")
if plan.get("dt_s") != 0.1:
    errors.append(f"plan.json: dt_s is {plan.get('dt_s')}, expected 0.1")
if plan.get("feasible") is not True:
    errors.append("plan.json: the default scenario is not feasible")

required = ["t", "robot", "x", "y", "heading", "v", "omega", "curvature", "v_left", "v_right", "accel",
            "v_paper", "omega_paper", "v_left_paper", "v_right_paper"]
with open(sys.argv[2], newline="") as f:
    rows = list(csv.reader(f))
header = rows[0]
if header[:len(required)] != required:
    errors.append(f"plan.csv: header {header} does not start with {required}")
body = rows[1:]
if len(body) != plan.get("samples", -1) * len(robots):
    errors.append(f"plan.csv: {len(body)} rows, expected {plan.get('samples')} samples x {len(robots)} robots")
if any(len(row) != len(header) for row in body):
    errors.append("plan.csv: a row has a different number of fields than the header")
# One row per robot per sample, starting at 0 and ending exactly at the profile's duration.
times = [float(row[0]) for row in body if row[1] == "leader"]
if times and (times[0] != 0.0 or abs(times[-1] - plan["profile"]["duration_s"]) > 1e-9):
    errors.append(f"plan.csv: times run from {times[0]} to {times[-1]}, expected 0 to {plan['profile']['duration_s']}")
if any(b <= a for a, b in zip(times, times[1:])):
    errors.append("plan.csv: the leader's times do not increase")
if any(not math.isfinite(float(value)) for row in body for value in row[2:]):
    errors.append("plan.csv: a value is not finite")
for e in errors:
    print("FAIL:", e)
sys.exit(1 if errors else 0)
EOF

# --- a refused scenario: file:line: key on stderr, non-zero exit, no output directory ---------------
cat >"$work/bad.yaml" <<'EOF'
# an unknown key on line 3
leader:
  max_sped: 1.5
EOF
if "$formation" plan "$work/bad.yaml" --out "$work/bad-out" >"$work/bad.log" 2>&1; then
  fail "formation plan accepted bad.yaml"
fi
grep -q "bad.yaml:3: leader.max_sped: " "$work/bad.log" || { fail "no 'bad.yaml:3: leader.max_sped:' in the error"; cat "$work/bad.log"; }
grep -q "leader.max_speed" "$work/bad.log" || fail "the error does not suggest leader.max_speed"
[[ -e "$work/bad-out" ]] && fail "a refused scenario created its output directory"

# A value that breaks a rule, refused the same way.
printf 'leader:\n  max_speed: 1\n  max_accel: -2\n' >"$work/negative.yaml"
if "$formation" plan "$work/negative.yaml" --out "$work/negative-out" >"$work/negative.log" 2>&1; then
  fail "formation plan accepted a negative acceleration"
fi
grep -q "negative.yaml:3: leader.max_accel: " "$work/negative.log" || { fail "no 'negative.yaml:3: leader.max_accel:'"; cat "$work/negative.log"; }
[[ -e "$work/negative-out" ]] && fail "a refused scenario created its output directory"

# An infeasible plan (wheel limit below the leader's speed) is refused unless --allow-infeasible.
printf 'robot:\n  max_wheel_speed: 0.5\nsim:\n  dt: 0.1\n' >"$work/slow_wheels.yaml"
if "$formation" plan "$work/slow_wheels.yaml" --out "$work/slow-out" --no-report >"$work/slow.log" 2>&1; then
  fail "formation plan accepted a plan that breaks robot.max_wheel_speed"
fi
grep -q "robot.max_wheel_speed" "$work/slow.log" || fail "the refusal does not name robot.max_wheel_speed"
[[ -e "$work/slow-out" ]] && fail "a refused plan created its output directory"
"$formation" plan "$work/slow_wheels.yaml" --out "$work/slow-out" --no-report --allow-infeasible >/dev/null 2>&1 ||
  fail "--allow-infeasible did not write the infeasible plan"
python3 -c 'import json,sys; p=json.load(open(sys.argv[1])); sys.exit(0 if p["feasible"] is False else 1)' \
  "$work/slow-out/plan.json" || fail "the infeasible plan's plan.json does not say feasible: false"

# leader.path: auto without a route (examples/refused/no_route.yaml): exit 1, the reason, nothing written.
no_route="$(dirname "$0")/../../examples/refused/no_route.yaml"
"$formation" plan "$no_route" --out "$work/no-route" --no-report >"$work/no_route.log" 2>&1
[[ $? -eq 1 ]] || fail "a scenario without a route did not exit with 1"
grep -q "no_route.yaml:[0-9]*: leader.path: auto: no route from \[0, 0\] to \[120, 0\]" "$work/no_route.log" ||
  { fail "no 'leader.path: auto: no route' in the refusal"; cat "$work/no_route.log"; }
grep -q "the narrowest passage of the widest way is 12 m, between wall_south and wall_north" "$work/no_route.log" ||
  { fail "the refusal does not name the 12 m passage"; cat "$work/no_route.log"; }
[[ -e "$work/no-route" ]] && fail "a scenario without a route created its output directory"

# --- formation scenario round-trips through formation plan ------------------------------------------
"$formation" scenario >"$work/default.yaml" || fail "formation scenario exited with $?"
grep -q "^  dt: 0.01 " "$work/default.yaml" || fail "the default scenario does not print sim.dt as '  dt: 0.01'"
sed 's/^  dt: 0.01 /  dt: 0.1 /' "$work/default.yaml" >"$work/default_coarse.yaml"
if "$formation" plan "$work/default_coarse.yaml" --out "$work/roundtrip" --no-report >/dev/null 2>&1; then
  for file in plan.json plan.csv; do
    cmp -s "$work/out/$file" "$work/roundtrip/$file" ||
      fail "$file of the printed default scenario differs from that of the built-in defaults"
  done
else
  fail "formation plan refused the file printed by formation scenario"
fi

# --- help -------------------------------------------------------------------------------------------
"$formation" --help >"$work/help.txt" 2>&1 || fail "formation --help exited with $?"
for word in plan scenario; do grep -q "$word" "$work/help.txt" || fail "formation --help does not mention $word"; done
"$formation" plan --help >"$work/plan_help.txt" 2>&1 || fail "formation plan --help exited with $?"
for word in --out scenario --no-report --allow-infeasible; do
  grep -q -- "$word" "$work/plan_help.txt" || fail "formation plan --help does not mention $word"
done
if "$formation" >/dev/null 2>&1; then fail "formation without a subcommand exited 0"; fi

[[ $status -eq 0 ]] && echo "PASS: formation plan and formation scenario"
exit $status
