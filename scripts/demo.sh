#!/usr/bin/env bash
# Quick start: install what is missing, build, and run the default scenario into formation-out/.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DFORMATION_BUILD_TESTS=OFF
cmake --build build -j"$(nproc)" --target formation_cli
build/formation run --out formation-out "$@"
