#!/usr/bin/env bash
# docs/scenario-keys.md is `formation scenario --markdown` below its marker line: this fails when the page
# and the command differ, and with --update rewrites the page's table from the command.
# Usage: test_scenario_keys.sh FORMATION_EXE docs/scenario-keys.md [--update]
set -euo pipefail
formation=$1 page=$2
marker='<!-- generated: everything below is the output of `formation scenario --markdown` -->'
line=$(grep -nxF -- "$marker" "$page" | cut -d: -f1)
[[ -n "$line" ]] || { echo "FAIL: $page has no line: $marker"; exit 1; }
expected=$(mktemp) actual=$(mktemp)
trap 'rm -f "$expected" "$actual"' EXIT
"$formation" scenario --markdown >"$expected"
tail -n +"$((line + 1))" "$page" >"$actual"
if [[ "${3:-}" == "--update" ]]; then
  { head -n "$line" "$page"; cat "$expected"; } >"$actual"
  cp "$actual" "$page"
  echo "rewrote the table of $page"
  exit 0
fi
if ! diff -u "$actual" "$expected"; then
  echo "FAIL: $page differs from \`formation scenario --markdown\` (above: - the page, + the command);"
  echo "      regenerate it with: bash tests/docs/test_scenario_keys.sh build/formation $page --update"
  exit 1
fi
echo "$page equals \`formation scenario --markdown\`"
