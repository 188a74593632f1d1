"""Times formation.Plan.reference on 10^6 random times of the default plan's left follower, against the
C++ loop that it wraps (bench_plan's BM_ReferenceAtMillionTimes, when its path is given).

    PYTHONPATH=build/python python3 bench/bench_python_reference.py [build/bench/bench_plan]
"""

import json
import subprocess
import sys
import time

import numpy as np

import formation


def main() -> None:
    plan = formation.plan()
    times = np.random.default_rng(20261216).uniform(0.0, plan.duration, 1_000_000)
    plan.reference("left", times[:1000])  # warm-up
    best = min(_timed(lambda: plan.reference("left", times)) for _ in range(5))
    print(f"Plan.reference, 10^6 times: {best * 1e3:.1f} ms ({best * 1e3:.1f} ns per time)")
    if len(sys.argv) > 1:
        output = subprocess.run([sys.argv[1], "--benchmark_filter=BM_ReferenceAtMillionTimes",
                                 "--benchmark_format=json", "--benchmark_repetitions=5",
                                 "--benchmark_report_aggregates_only=true"],
                                check=True, capture_output=True, text=True).stdout
        runs = json.loads(output)["benchmarks"]
        cpp = min(r["real_time"] for r in runs if r.get("aggregate_name") in ("mean", "median")) / 1e3
        print(f"C++ reference_at loop, 10^6 times: {cpp * 1e3:.1f} ms; Python / C++ = {best / cpp:.2f}")


def _timed(call) -> float:
    start = time.perf_counter()
    call()
    return time.perf_counter() - start


if __name__ == "__main__":
    main()
