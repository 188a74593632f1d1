"""Every public call with seeded random arguments: wrong types, NaN, infinities, extremes, empty and odd
shapes. A call either returns finite results or raises TypeError, ValueError (ScenarioError and
InfeasiblePlanError are ValueErrors) or, for a robot or a dict key that is not there, LookupError; nothing
else (no RuntimeError, no SystemError, no crash, no NaN or inf in a result). FORMATION_PYTHON_FUZZ_SEED
and FORMATION_PYTHON_FUZZ_ROUNDS (default 1 and 150 calls per function) choose the inputs."""

import copy
import math
import os

import numpy as np
import pytest

import formation
from conftest import SHORT_SCENARIO

SEED = int(os.environ.get("FORMATION_PYTHON_FUZZ_SEED", "1"))
ROUNDS = int(os.environ.get("FORMATION_PYTHON_FUZZ_ROUNDS", "150"))
ALLOWED = (TypeError, ValueError, LookupError)
# A budget that keeps any accepted random scenario quick to plan: beyond it, the plan is refused.
BUDGET = 2e5

NUMBERS = [0, 1, -1, 2, 0.5, -0.0, 1e-300, -1e-300, 5e-324, 1e6, -1e6, 1e9, 1e12, 1e300, -1e300, 1.7976931348623157e308,
           math.nan, math.inf, -math.inf, 2**31, 2**63, 2**64, -(2**63), 10**400, np.float32(2.5), np.int64(3),
           np.uint64(2**64 - 1), np.float64(np.nan), np.bool_(True)]
EXTREMES = np.array([math.nan, math.inf, -math.inf, 1e300, -1e300, 1e-300, 5e-324, -0.0, 1e6, -1e6, 1e9])
OTHERS = [None, True, False, "3", "", "nan", b"1", [], [1.0], [[1.0, 2.0]], {}, {"x": 1}, (), object(), 1j,
          np.zeros(0), np.zeros((2, 2)), np.array(["1", "2"]), np.array([1.0, np.nan]), np.full(3, np.inf),
          np.array([True, False]), np.array([None, 1.0], dtype=object), np.linspace(-1e300, 1e300, 5)]


class Shifting:
    """An array-like whose __array__ is different at every call."""

    def __init__(self, rng):
        self.rng = rng

    def __array__(self, dtype=None, copy=None):
        return np.zeros(int(self.rng.integers(0, 4)))


def value(rng, numbers_only=False):
    pool = NUMBERS if numbers_only or rng.random() < 0.6 else OTHERS
    item = pool[int(rng.integers(len(pool)))]
    if not numbers_only and rng.random() < 0.03:
        return Shifting(rng)
    return item


def array(rng):
    """Mostly plausible arrays of numbers, often with an extreme or a NaN, sometimes anything."""
    if rng.random() < 0.3:
        return value(rng)
    size = int(rng.integers(0, 6))
    values = rng.uniform(-50.0, 50.0, size)
    if size and rng.random() < 0.5:
        values[int(rng.integers(size))] = rng.choice(EXTREMES)
    return values if rng.random() < 0.7 else values.tolist()


def pose(rng):
    if rng.random() < 0.2:
        return value(rng)
    return [value(rng, True) if rng.random() < 0.2 else rng.uniform(-20, 20) for _ in range(int(rng.integers(2, 5)))]


def assert_finite(result, where):
    """Every number in a result (dicts, lists, arrays, the objects' numeric properties) is finite."""
    if isinstance(result, dict):
        for key, item in result.items():
            assert_finite(item, f"{where}[{key!r}]")
    elif isinstance(result, (list, tuple)):
        for index, item in enumerate(result):
            assert_finite(item, f"{where}[{index}]")
    elif isinstance(result, np.ndarray):
        if result.dtype.kind in "fc":
            assert np.isfinite(result).all(), f"{where}: {result}"
    elif isinstance(result, (float, np.floating)):
        assert math.isfinite(result), f"{where}: {result}"
    elif isinstance(result, formation.Path):
        assert_finite([result.length, result.parameter_end], where)
    elif isinstance(result, formation.VelocityProfile):
        assert_finite([result.length, result.duration, result.accel_time, result.cruise_end, result.peak_speed], where)
    elif isinstance(result, formation.Plan):
        assert_finite(result.duration, where)


def call(function, *args, **kwargs):
    """The call's result, checked finite, or None when it raised an allowed error."""
    try:
        result = function(*args, **kwargs)
    except ALLOWED:
        return None
    except Exception as error:  # noqa: BLE001 - what the test is for
        pytest.fail(f"{function.__qualname__}(*{args!r}, **{kwargs!r}) raised {type(error).__name__}: {error}")
    assert_finite(result, function.__qualname__)
    return result


@pytest.fixture(scope="module")
def plan():
    return formation.plan(SHORT_SCENARIO)


def test_paths_and_profiles():
    rng = np.random.default_rng([SEED, 1])
    for _ in range(ROUNDS):
        path = call(formation.cubic_path, pose(rng), pose(rng))
        kind = ["hermite", "quintic", "cubic", "spline", value(rng)][int(rng.integers(5))]
        via = [[rng.uniform(-20, 20) for _ in range(int(rng.integers(1, 4)))] if rng.random() < 0.8 else value(rng)
               for _ in range(int(rng.integers(0, 3)))]
        route = call(formation.route, kind, pose(rng), pose(rng), via if rng.random() < 0.9 else value(rng))
        for made in (path, route):
            if made is not None:
                for method in (made.evaluate, made.at_arc_length, made.arc_length, made.parameter_at):
                    call(method, array(rng))
        profile = call(formation.velocity_profile, value(rng), value(rng), value(rng))
        if rng.random() < 0.5:
            profile = call(formation.velocity_profile, *(rng.uniform(1e-3, 100.0, 3)))
        if profile is not None:
            call(profile.at, array(rng))
            call(profile.time_at, array(rng))


def test_formations_and_tracking():
    rng = np.random.default_rng([SEED, 2])
    shapes = ["triangle", "line", "column", "wedge", "diamond", "grid", "custom", "blob"]
    for _ in range(ROUNDS):
        followers = [{"name": ["a", "b", 3][int(rng.integers(3))], "x": value(rng), "y": rng.uniform(-5, 5)}
                     for _ in range(int(rng.integers(0, 3)))]
        kwargs = {name: value(rng) for name in ("side", "spacing", "count", "columns") if rng.random() < 0.5}
        call(formation.formation_offsets, shapes[int(rng.integers(len(shapes)))], followers=followers, **kwargs)
        size = int(rng.integers(0, 4))
        reference = {name: array(rng) if rng.random() < 0.3 else rng.uniform(-5, 5, size)
                     for name in ("x", "y", "heading", "v", "omega") if rng.random() < 0.95}
        gains = {name: value(rng) for name in ("k_x", "k_y", "k_theta") if rng.random() < 0.3}
        estimate = [array(rng) if rng.random() < 0.3 else rng.uniform(-5, 5, size) for _ in range(3)]
        call(formation.kanayama, reference, *estimate, **gains)


def test_uwb():
    rng = np.random.default_rng([SEED, 3])
    for _ in range(ROUNDS):
        count = int(rng.integers(0, 6))
        anchors = rng.uniform(-30, 30, (count, 3))
        if rng.random() < 0.2 and count:
            anchors[int(rng.integers(count)), int(rng.integers(3))] = rng.choice(EXTREMES)
        if rng.random() < 0.2:
            anchors = value(rng)
        ranges = rng.uniform(0, 50, (int(rng.integers(1, 3)), count)) if rng.random() < 0.7 else array(rng)
        if rng.random() < 0.5 and isinstance(ranges, np.ndarray) and ranges.ndim == 2 and ranges.size:
            ranges = ranges[0]
        kwargs = {name: value(rng) for name in ("tag_height", "range_noise_std", "reject_outliers")
                  if rng.random() < 0.3}
        call(formation.uwb_fix, anchors, ranges, **kwargs)
        xy = rng.uniform(-40, 40, (int(rng.integers(1, 4)), 2)) if rng.random() < 0.7 else array(rng)
        kwargs.pop("reject_outliers", None)
        call(formation.position_crb, anchors, xy, **kwargs)


def test_plans_and_runs(plan, tmp_path):
    rng = np.random.default_rng([SEED, 4])
    leaves = []

    def walk(tree, prefix):
        for key, item in tree.items():
            if isinstance(item, dict):
                walk(item, prefix + (key,))
            else:
                leaves.append(prefix + (key,))

    defaults = formation.default_scenario()
    walk(defaults, ())
    planned = 0
    for round_ in range(ROUNDS):
        scenario = copy.deepcopy(SHORT_SCENARIO)
        for _ in range(int(rng.integers(1, 4))):
            *sections, key = leaves[int(rng.integers(len(leaves)))]
            node, default = scenario, defaults
            for section in sections:
                node = node.setdefault(section, {}) if isinstance(node.get(section, {}), dict) else {}
                default = default[section]
            default = default[key]
            # Half of the values near the default (mostly accepted, so that plans are made), half anything.
            plausible = isinstance(default, float) and rng.random() < 0.5
            node[key] = default * rng.uniform(0.5, 2.0) if plausible else value(rng)
        kwargs = {"max_samples": BUDGET}
        if rng.random() < 0.1:
            kwargs["allow_infeasible"] = value(rng)
        if rng.random() < 0.1:
            kwargs["max_samples"] = value(rng)
            if isinstance(kwargs["max_samples"], (int, float)) and kwargs["max_samples"] > BUDGET:
                kwargs["max_samples"] = BUDGET
        made = call(formation.plan, scenario, **kwargs)
        planned += made is not None
        if made is not None and round_ % 10 == 0:
            call(formation.simulate, made, seed=value(rng) if rng.random() < 0.5 else int(rng.integers(2**63)),
                 threads=1 if rng.random() < 0.8 else value(rng))
        robot = [0, 1, 2, 3, -1, "left", "nobody", value(rng)][int(rng.integers(8))]
        call(plan.reference, robot, array(rng))
    assert planned >= ROUNDS // 20, f"only {planned} of {ROUNDS} random scenarios planned: too few to fuzz plans"
    call(plan.write, tmp_path / "out", report=value(rng))
    call(formation.simulate, plan, seed=value(rng), threads=value(rng), allow_infeasible=value(rng))
