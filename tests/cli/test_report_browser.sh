#!/usr/bin/env bash
# The real report of `formation run` and `formation plan`, opened in headless Chromium; and the report of a
# 1,000-robot run (series of the first 50 robots, the playback drawing all of them from `swarm`); a run
# under regulated pure pursuit (its law in the overview, its look-ahead points in the playback); and the run
# of examples/obstacle_field.yaml, whose paths and playback draw the obstacles and the arena; and a tight
# triangle with a push that its safety filters must stop, whose paths and safety figure mark where and when
# they acted.
set -euo pipefail
formation=$1 node=$2 checker=$3 out=$4
rm -rf "$out"
mkdir -p "$out"
"$formation" run --out "$out/run" >/dev/null
printf 'sim: {duration: 40}\ncontrol: {law: regulated_pure_pursuit}\n' >"$out/pursuit.yaml"
"$formation" run "$out/pursuit.yaml" --out "$out/pursuit" >/dev/null
"$formation" plan "$(dirname "$0")/../../examples/route_wedge.yaml" --out "$out/plan" >/dev/null
"$formation" run "$(dirname "$0")/../../examples/obstacle_field.yaml" --out "$out/obstacles" >/dev/null
cat >"$out/swarm.yaml" <<'YAML'
# 1,000 robots: the leader and a grid of 999 followers.
formation: {shape: grid, count: 999, columns: 32, spacing: 3.0}
leader: {start: {x: 0, y: 0, heading_deg: 0}, goal: {x: 30, y: 0, heading_deg: 0}}
sim: {duration: 10}
output: {rate: 1}
YAML
"$formation" run "$out/swarm.yaml" --out "$out/swarm" >/dev/null
cat >"$out/push.yaml" <<'YAML'
leader: {goal: {x: 12.0, y: 0.0, heading_deg: 0.0}}
formation: {side: 1.2}
robot: {min_separation: 1.0}
sim: {settle_time: 15.0}
faults: {pushes: [{robot: right, time: 4.0, dx: 0.0, dy: 2.4}]}
YAML
"$formation" run "$out/push.yaml" --out "$out/push" >/dev/null
grep -q '"marks":\[{' "$out/push/report.html" || { echo "the push run's report marks no intervention"; exit 1; }
"$node" "$checker" --out "$out/screenshots" --kind run "$out/run/report.html" --kind plan "$out/plan/report.html" \
  --kind run "$out/swarm/report.html" --kind run "$out/pursuit/report.html" "$out/obstacles/report.html" "$out/push/report.html"
