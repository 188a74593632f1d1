"""A loop of 10⁴ plans and of 10³ runs keeps memory and the count of live Python objects flat."""

import gc
import resource

import pytest

import formation

TINY = {
    "leader": {"start": {"x": 0.0, "y": 0.0, "heading_deg": 0.0}, "goal": {"x": 2.0, "y": 0.0, "heading_deg": 0.0}},
    "formation": {"side": 1.0},
    "robot": {"min_separation": 0.3, "radius": 0.1},
    "sim": {"dt": 0.1, "settle_time": 0.4},
}


def resident_kib() -> int:
    with open("/proc/self/statm") as file:
        return int(file.read().split()[1]) * resource.getpagesize() // 1024


@pytest.mark.slow
def test_ten_thousand_plans_keep_memory_flat():
    def one():
        plan = formation.plan(TINY)
        plan.reference("left", plan.times)
        return plan.info

    for _ in range(500):  # allocators and caches reach their steady state
        one()
    gc.collect()
    objects, before = len(gc.get_objects()), resident_kib()
    for _ in range(10_000):
        one()
    gc.collect()
    # A leaked info or reference dict would add 10⁴ live objects; leaked arrays about 25 MB.
    assert len(gc.get_objects()) - objects < 100
    assert resident_kib() - before < 8 * 1024


@pytest.mark.slow
def test_a_thousand_runs_keep_memory_flat():
    plan = formation.plan(TINY)
    for _ in range(100):
        formation.simulate(plan).table()
    gc.collect()
    objects, before = len(gc.get_objects()), resident_kib()
    for _ in range(1000):
        formation.simulate(plan).table()
    gc.collect()
    assert len(gc.get_objects()) - objects < 100
    assert resident_kib() - before < 8 * 1024
