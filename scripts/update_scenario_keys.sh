#!/usr/bin/env bash
# Rewrites the table of docs/scenario-keys.md (everything below its marker line) from
# `formation scenario --markdown`; ScenarioFile.TheKeyTablePageIsTheGeneratedOne fails until it is done.
# Usage: scripts/update_scenario_keys.sh [FORMATION_EXE (default: build/formation)]
set -euo pipefail
cd "$(dirname "$0")/.."
formation=${1:-build/formation} page=docs/scenario-keys.md
marker='<!-- generated: everything below is the output of `formation scenario --markdown` -->'
line=$(grep -nxF -- "$marker" "$page" | cut -d: -f1)
[[ -n "$line" ]] || { echo "$page has no line: $marker" >&2; exit 1; }
table=$("$formation" scenario --markdown)
{ head -n "$line" "$page"; printf '%s\n' "$table"; } >"$page.new"
mv "$page.new" "$page"
echo "rewrote the table of $page"
