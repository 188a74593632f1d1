#!/usr/bin/env bash
# Quick start: install what is missing, build, and run the default scenario into formation-out/.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DFORMATION_BUILD_TESTS=OFF -DFORMATION_BUILD_BENCH=OFF
# The command, the DDS runtime and the Python module (build/python: PYTHONPATH=build/python python3).
cmake --build build -j"$(nproc)"
build/formation run --out formation-out "$@"
