#!/usr/bin/env bash
# `formation run` is deterministic: the same scenario and seed give byte-identical files, and another
# sim.seed gives other robots. Usage: test_run_cli.sh PATH/TO/formation
set -euo pipefail

formation=${1:?usage: test_run_cli.sh PATH/TO/formation}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

# A short run that draws from every random generator: range noise, losses and outliers, encoder noise,
# a push and an anchor failure.
cat >"$work/scenario.yaml" <<'EOF'
leader:
  goal: {x: 40, y: 10, heading_deg: 30}
sim:
  duration: 25
  seed: 7
uwb:
  loss_probability: 0.05
  outlier_probability: 0.02
faults:
  pushes: [{robot: left, time: 12, dx: 0, dy: 0.5}]
  anchor_failures: [{anchor: 2, time: 18}]
EOF
sed 's/seed: 7/seed: 8/' "$work/scenario.yaml" >"$work/other_seed.yaml"

"$formation" run "$work/scenario.yaml" --out "$work/first" >"$work/first.log"
"$formation" run "$work/scenario.yaml" --out "$work/second" >"$work/second.log"
"$formation" run "$work/other_seed.yaml" --out "$work/third" >"$work/third.log"

status=0
# The files docs/outputs.md names must be there; every file the command writes (the report too) must be
# byte-identical between the two runs.
required_files="plan.json plan.csv robots.csv summary.json"
for file in $required_files; do
  if [[ ! -s "$work/first/$file" ]]; then
    echo "FAIL: run wrote no $file"
    status=1
  fi
done
first_listing=$(cd "$work/first" && ls | sort)
second_listing=$(cd "$work/second" && ls | sort)
if [[ "$first_listing" != "$second_listing" ]]; then
  echo "FAIL: the two runs wrote different files: '$first_listing' and '$second_listing'"
  status=1
fi
for file in $first_listing; do
  if ! cmp "$work/first/$file" "$work/second/$file"; then
    echo "FAIL: $file differs between two runs of the same scenario and seed"
    status=1
  fi
done
# What the command prints, up to the output directory's name.
if ! diff <(sed "s|$work/first|OUT|g" "$work/first.log") <(sed "s|$work/second|OUT|g" "$work/second.log"); then
  echo "FAIL: the printed summaries of two identical runs differ"
  status=1
fi
if cmp -s "$work/first/robots.csv" "$work/third/robots.csv"; then
  echo "FAIL: robots.csv is the same with sim.seed 7 and 8"
  status=1
fi
# The seed changes the robots, not the plan's references.
if ! cmp "$work/first/plan.csv" "$work/third/plan.csv"; then
  echo "FAIL: plan.csv depends on sim.seed"
  status=1
fi
# The file has the columns docs/outputs.md lists, in order, and one row per robot per sample.
required="t,robot,x_ref,y_ref,heading_ref,v_ref,omega_ref,x,y,heading,v,omega,v_left,v_right,x_est,y_est,heading_est"
header=$(head -n 1 "$work/first/robots.csv")
if [[ "$header" != "$required"* ]]; then
  echo "FAIL: robots.csv header '$header' does not start with '$required'"
  status=1
fi
rows=$(($(wc -l <"$work/first/robots.csv") - 1))
if [[ $rows -ne $((2501 * 3)) ]]; then
  echo "FAIL: robots.csv has $rows rows, expected 2501 samples x 3 robots"
  status=1
fi
[[ $status -eq 0 ]] && echo "PASS: formation run is deterministic for a seed and depends on it"
exit $status
