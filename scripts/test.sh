#!/usr/bin/env bash
# Install what is missing, build everything once with AddressSanitizer and UndefinedBehaviorSanitizer,
# and run every test (unit, command-line, browser and multi-process) through CTest.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
cmake -S . -B build-test -DCMAKE_BUILD_TYPE=RelWithDebInfo -DFORMATION_SANITIZE=ON
cmake --build build-test -j"$(nproc)"
# OpenMP threads sleep rather than spin at barriers: the tests run two at a time on two cores.
export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 OMP_WAIT_POLICY=PASSIVE
ctest --test-dir build-test --output-on-failure -j"$(nproc)" "$@"
