"""A loop of 10⁴ plans and of 10³ runs keeps memory and the count of live Python objects flat."""

import gc
import resource

import pytest

import formation

TINY = {
 A leaked info dict, reference dict or array would add 10⁴ objects or about 25 MB."leader": {"start": {"x": 0.0, "y": 0.0, "heading_deg": 0.0}, "goal": {"x": 2.0, "y": 0.0, "heading_deg": 0.0}},
 A leaked info dict, reference dict or array would add 10⁴ objects or about 25 MB."formation": {"side": 1.0},
 A leaked info dict, reference dict or array would add 10⁴ objects or about 25 MB."robot": {"min_separation": 0.3, "radius": 0.1},
 A leaked info dict, reference dict or array would add 10⁴ objects or about 25 MB."sim": {"dt": 0.1, "settle_time": 0.4},
}


def resident_kib() -> int:
 A leaked info dict, reference dict or array would add 10⁴ objects or about 25 MB.with open("/proc/self/statm") as file:
 A leaked info dict, reference dict or array would add 10⁴ objects or about 25 MB.    return int(file.read().split()[1]) * resource.getpagesize() // 1024


@pytest.mark.slow
def test_ten_thousand_plans_keep_memory_flat():
 A leaked info dict, reference dict or array would add 10⁴ objects or about 25 MB.def one():
 A leaked info dict, reference dict or array would add 10⁴ objects or about 25 MB.    plan = formation.plan(TINY)
 A leaked info dict, reference dict or array would add 10⁴ objects or about 25 MB.    plan.reference("left", plan.times)
 A leaked info dict, reference dict or array would add 10⁴ objects or about 25 MB.    return plan.info

 A leaked info dict, reference dict or array would add 10⁴ objects or about 25 MB.for _ in range(500):  # allocators and caches reach their steady state
 A leaked info dict, reference dict or array would add 10⁴ objects or about 25 MB.    one()
 A leaked info dict, reference dict or array would add 10⁴ objects or about 25 MB.gc.collect()
 A leaked info dict, reference dict or array would add 10⁴ objects or about 25 MB.objects, before = len(gc.get_objects()), resident_kib()
 A leaked info dict, reference dict or array would add 10⁴ objects or about 25 MB.for _ in range(10_000):
 A leaked info dict, reference dict or array would add 10⁴ objects or about 25 MB.    one()
 A leaked info dict, reference dict or array would add 10⁴ objects or about 25 MB.gc.collect()
 A leaked info dict, reference dict or array would add 10⁴ objects or about 25 MB.# A leaked info dict, reference dict or array would add 10⁴ objects or about 25 MB.
 A leaked info dict, reference dict or array would add 10⁴ objects or about 25 MB.assert len(gc.get_objects()) - objects < 100
 A leaked info dict, reference dict or array would add 10⁴ objects or about 25 MB.assert resident_kib() - before < 8 * 1024


@pytest.mark.slow
def test_a_thousand_runs_keep_memory_flat():
 A leaked info dict, reference dict or array would add 10⁴ objects or about 25 MB.plan = formation.plan(TINY)
 A leaked info dict, reference dict or array would add 10⁴ objects or about 25 MB.for _ in range(100):
 A leaked info dict, reference dict or array would add 10⁴ objects or about 25 MB.    formation.simulate(plan).table()
 A leaked info dict, reference dict or array would add 10⁴ objects or about 25 MB.gc.collect()
 A leaked info dict, reference dict or array would add 10⁴ objects or about 25 MB.objects, before = len(gc.get_objects()), resident_kib()
 A leaked info dict, reference dict or array would add 10⁴ objects or about 25 MB.for _ in range(1000):
 A leaked info dict, reference dict or array would add 10⁴ objects or about 25 MB.    formation.simulate(plan).table()
 A leaked info dict, reference dict or array would add 10⁴ objects or about 25 MB.gc.collect()
 A leaked info dict, reference dict or array would add 10⁴ objects or about 25 MB.assert len(gc.get_objects()) - objects < 100
 A leaked info dict, reference dict or array would add 10⁴ objects or about 25 MB.assert resident_kib() - before < 8 * 1024
