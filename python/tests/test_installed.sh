#!/usr/bin/env bash
# Installs the Python package alone (cmake --install --component python) into a fresh prefix and imports it
# from there, outside the build tree. The sanitizers' runtimes, in a sanitizer build, are preloaded into
# the interpreter only.
set -euo pipefail
build=$1 prefix=$2 python=$3 site=$4
rm -rf "$prefix"
cmake --install "$build" --component python --prefix "$prefix" >/dev/null
cd "$prefix"
env -u PYTHONPATH LD_PRELOAD="${FORMATION_PYTHON_PRELOAD:-}" PYTHONPATH="$prefix/$site" "$python" -c "
import formation
assert formation.__file__.startswith('$prefix/'), formation.__file__
plan = formation.plan()
assert plan.robots == ['leader', 'left', 'right'], plan.robots
print('imported', formation.__file__)
"
