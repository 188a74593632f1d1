#!/usr/bin/env bash
# Work the budget bounds, refused from the inputs before the work (docs/design.md, "The cost model"): a
# chain of followers 200 deep, plan.csv's rows from the plan's samples, a formation whose rows are over
# before any planning, a run whose pair checks are over, robots on top of each other, a --record over its
# budget before planning. Each
# refusal: exit 1, the key, the value and the limit, and nothing on disk. Usage: test_budget_cli.sh PATH/TO/formation
set -uo pipefail
source "$(dirname "$0")/common.sh"

# refused NAME EXPECTED ARGS...: exit 1, EXPECTED (a grep -F string) in the message, no --out, no --record.
refused() {
  local name=$1 expected=$2
  shift 2
  local rc=0
  "$formation" "$@" --out "$name-out" >"$name.log" 2>&1 || rc=$?
  (( rc == 1 )) || fail "$name: exit $rc, expected 1"
  grep -qF -- "$expected" "$name.log" || { fail "$name: no '$expected' in:"; cat "$name.log"; }
  [[ ! -e $name-out ]] || fail "$name: $name-out was written"
  [[ -z $(ls -A . | grep -v '\.\(log\|yaml\)$') ]] || { fail "$name: left behind:"; ls -A .; }
}

# A chain 200 deep costs each robot three frames of the tree per sample, at any depth: counted, and refused
# before the pass when over the budget.
{
  echo "formation:"
  echo "  followers:"
  parent=leader
  for i in $(seq 0 199); do
    echo "    - {name: f$i, x: -2.0, y: 0.0, leader: $parent}"
    parent=f$i
  done
} >chain.yaml
refused chain "chain.yaml: sim.dt: sampling the plan would need 29800517 samples (201 robots and 10 units of the \
leader's path per sample × 191.87948039 s / 0.01 s, 671 frames of the followers' tree per sample; limit 1000000" \
  plan chain.yaml --max-samples 1000000

# A 0.01 s run at sim.dt = 1e-5: robots.csv is short, plan.csv would hold every sample of the whole path.
printf 'sim: {dt: 1.0e-5, duration: 0.01}\n' >rows.yaml
refused rows 'output.rate: plan.csv would hold 57563' run rows.yaml

# 50 001 robots: refused for their rows before planning (a plan would take a minute).
printf 'formation: {shape: grid, count: 50000, columns: 200}\n' >swarm.yaml
refused swarm 'output.rate: plan.csv would hold 959' plan swarm.yaml

# 2000 robots whose footprints overlap every neighbour within 400 m: the run's pair checks are over the
# budget, refused before the run.
cat >pairs.yaml <<'YAML'
robot: {radius: 100.0}
leader: {start: {x: 0.0, y: 0.0, heading_deg: 0.0}, goal: {x: 20.0, y: 0.0, heading_deg: 0.0}}
formation: {shape: grid, count: 2000, columns: 45, spacing: 3.0}
output: {rate: 1.0}
sim: {duration: 1.0}
YAML
refused pairs 'robot.radius: a run of 1 s in steps of 0.01 s for 2001 robots would need at least' \
  run pairs.yaml --allow-infeasible --no-report
refused pairs-limit 'at most 1000000 pairs in any case' run pairs.yaml --allow-infeasible --no-report
# Fewer pairs, a smaller budget: the pairs' units (0.1 each per step) are what passes it; most of them are
# the formation's own pairs (edges and nearest neighbours), so the key is the formation's size.
sed -e 's/radius: 100.0/radius: 2.0/' -e 's/x: 20.0/x: 0.01/' pairs.yaml >few-pairs.yaml
refused few-pairs 'formation.count: a run of 1 s in steps of 0.01 s for 2001 robots would need at least 316302 samples: 204102 robot-steps and, each step, 4500 pairs within 2 × robot.radius = 4 m' run few-pairs.yaml --allow-infeasible --no-report --max-samples 250000

# 10 000 followers at one offset: the closest approach's pairs (all of them) are refused before the pass.
{
  echo "output: {rate: 0.05}"
  echo "formation:"
  echo "  followers:"
  for i in $(seq 0 9999); do echo "    - {name: f$i, x: -1.0, y: 0.0}"; done
} >stacked.yaml
refused stacked 'formation.followers: the closest approach would check more than 1000000 pairs of robots within 0.001 m' \
  plan stacked.yaml --allow-infeasible

# A recording over its budget, refused before planning; the file is not made.
printf 'formation: {shape: grid, count: 4000, columns: 64}\noutput: {rate: 1.0}\n' >record.yaml
if "$formation" run --help | grep -q -- --record; then
  refused record '--record: the run would record' run record.yaml --record big.mcap
  [[ ! -e big.mcap ]] || fail "record: big.mcap was written"
fi

exit $status
