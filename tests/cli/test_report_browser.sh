#!/usr/bin/env bash
# The real report of `formation run` and `formation plan`, opened in headless Chromium.
set -euo pipefail
formation=$1 node=$2 checker=$3 out=$4
rm -rf "$out"
"$formation" run --out "$out/run" >/dev/null
"$formation" plan "$(dirname "$0")/../../examples/route_wedge.yaml" --out "$out/plan" >/dev/null
"$node" "$checker" --out "$out/screenshots" --kind run "$out/run/report.html" --kind plan "$out/plan/report.html"
