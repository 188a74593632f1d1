#!/usr/bin/env bash
# Install what is missing, build everything once with AddressSanitizer and UndefinedBehaviorSanitizer,
# and run every test (unit, command-line, browser and multi-process) through CTest.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
# Line tables (-g1, which keeps inlined frames) are all the sanitizers' reports use; full debug info made
# every compile a third slower. No test runs the benchmarks, so they are not built here.
cmake -S . -B build-test -DCMAKE_BUILD_TYPE=RelWithDebInfo -DFORMATION_SANITIZE=ON -DFORMATION_BUILD_BENCH=OFF \
      "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O2 -g1 -DNDEBUG" "-DCMAKE_C_FLAGS_RELWITHDEBINFO=-O2 -g1 -DNDEBUG"
cmake --build build-test -j"$(nproc)"
export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
ctest --test-dir build-test --output-on-failure -j"$(nproc)" "$@"
