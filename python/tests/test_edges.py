"""Arguments at the edges: objects that change under conversion, extreme finite numbers, wrong types.
Every result is finite or refused, a wrong type is a TypeError, and each message names the argument."""

import numpy as np
import pytest

import formation
from conftest import SHORT_SCENARIO

ANCHORS = np.array([[0.0, 0.0, 3.0], [20.0, 0.0, 3.0], [0.0, 20.0, 3.0], [20.0, 20.0, 3.0]])
REFERENCE = {"x": [0.0], "y": [0.0], "heading": [0.0], "v": [1.0], "omega": [0.0]}


@pytest.fixture(scope="module")
def plan():
    return formation.plan(SHORT_SCENARIO)


class Shifting:
    """An array-like whose __array__ gives `first` once, then `later` on every further call."""

    def __init__(self, first, later):
        self.first, self.later, self.calls = np.asarray(first), np.asarray(later), 0

    def __array__(self, dtype=None, copy=None):
        self.calls += 1
        return self.first if self.calls == 1 else self.later


@pytest.mark.parametrize("first, later", [(2.0, np.zeros(0)), (2.0, np.zeros(10**6)), ([1.0, 2.0], 5.0),
                                          ([1.0, 2.0], np.zeros((3, 3)))])
def test_an_array_like_is_read_once(plan, first, later):
    times = Shifting(first, later)
    got = plan.reference("left", times)
    assert times.calls == 1
    expected = plan.reference("left", np.asarray(first, dtype=float))
    assert got.keys() == expected.keys()
    for name in got:
        assert np.array_equal(got[name], expected[name])
        assert np.shape(got[name]) == np.shape(first)


def test_every_vectorised_call_reads_its_arrays_once():
    path = formation.route("hermite", (0, 0, 0), (20, 5, 0.5))
    for call in (path.evaluate, path.at_arc_length, path.arc_length, path.parameter_at,
                 formation.velocity_profile(10.0, 1.0, 0.5).at, formation.velocity_profile(10.0, 1.0, 0.5).time_at):
        values = Shifting([0.5, 1.0], np.zeros(0))
        call(values)
        assert values.calls == 1, call
    xy = Shifting([5.0, 5.0], np.zeros((0, 2)))
    assert formation.position_crb(ANCHORS, xy).shape == (2, 2) and xy.calls == 1
    ranges = Shifting(np.linalg.norm(ANCHORS - [5.0, 5.0, 0.3], axis=1), np.zeros(0))
    assert formation.uwb_fix(ANCHORS, ranges)["status"] == "ok" and ranges.calls == 1


@pytest.mark.parametrize("call, message", [
    (lambda: formation.velocity_profile(1e300, 1.0, 1.0), r"length: 1e\+300 m must be at most 1e9 m"),
    (lambda: formation.velocity_profile(1.0, 1e300, 1.0), r"max_speed: 1e\+300 m/s must be at most 100 m/s"),
    (lambda: formation.velocity_profile(1e9, 1e-300, 1.0), "max_speed: 1e-300 m/s must be at least 0.001 m/s"),
    (lambda: formation.velocity_profile(1.0, 1.0, 1e-300), r"max_accel: 1e-300 m/s\^2 must be at least 0.001 m/s\^2"),
    (lambda: formation.kanayama(dict(REFERENCE, x=[1e300]), [0.0], [0.0], [0.0]),
     r"reference\['x'\]\[0\]: 1e\+300 m must be at most 1e6 m"),
    (lambda: formation.kanayama(REFERENCE, [0.0], [-1e300], [0.0]), r"y\[0\]: -1e\+300 m must be at least -1e6 m"),
    (lambda: formation.kanayama(dict(REFERENCE, v=[1e300]), [0.0], [0.0], [0.0]),
     r"reference\['v'\]\[0\]: 1e\+300 m/s must be at most 1000 m/s"),
    (lambda: formation.kanayama(dict(REFERENCE, omega=[-1e300]), [0.0], [0.0], [0.0]),
     r"reference\['omega'\]\[0\]: -1e\+300 rad/s must be at least -10000 rad/s"),
    (lambda: formation.kanayama(REFERENCE, [0.0], [0.0], [1e300]), r"heading\[0\]: 1e\+300 rad must be at most 1e6 rad"),
    (lambda: formation.kanayama(REFERENCE, [0.0], [0.0], [0.0], k_x=1e300), "k_x"),
    (lambda: formation.position_crb(ANCHORS, [1.0, 1.0], range_noise_std=1e-300),
     "range_noise_std: 1e-300 m must be at least 1e-9 m"),
    (lambda: formation.position_crb(ANCHORS, [1.0, 1.0], tag_height=1e300), "tag_height: 1e\\+300 m must be at most"),
    (lambda: formation.position_crb(ANCHORS * 1e300, [1.0, 1.0]), r"anchors\[0\]\[2\]: 3e\+300 m must be at most 1e6 m"),
    (lambda: formation.position_crb(ANCHORS, [1e300, 1.0]), "xy: 1e\\+300 m must be at most 1e6 m"),
    (lambda: formation.position_crb(ANCHORS[:2], [[1.0, 1.0], [10.0, 0.0]]),
     r"xy\[1\]: the anchors do not fix a position there"),
    (lambda: formation.uwb_fix(ANCHORS, [1e300, 1.0, 1.0, 1.0]), r"ranges: 1e\+300 is not NaN \(no range\) or a range"),
    (lambda: formation.uwb_fix(ANCHORS, [1.0, 1.0, 1.0, 1.0], range_noise_std=1e300), "range_noise_std"),
])
def test_extreme_finite_inputs_are_refused(call, message):
    with pytest.raises(ValueError, match=message):
        call()


def test_the_largest_accepted_inputs_give_finite_results():
    profile = formation.velocity_profile(1e9, 100.0, 1e-3)
    samples = profile.at(np.array([0.0, 1.0, profile.duration / 2, profile.duration, 1e300]))
    assert all(np.isfinite(value).all() for value in samples.values())
    assert np.isfinite([profile.duration, profile.peak_speed, profile.accel_time, profile.cruise_end]).all()
    assert np.isfinite(profile.time_at(np.array([0.0, 1e9, 1e300]))).all()
    command = formation.kanayama({"x": [1e6], "y": [-1e6], "heading": [1e6], "v": [1e3], "omega": [-1e4]},
                                 [-1e6], [1e6], [-1e6], k_x=1e4, k_y=1e4, k_theta=1e4)
    assert np.isfinite(command["v"]).all() and np.isfinite(command["omega"]).all()
    far = np.array([[-1e6, -1e6, 1e4], [1e6, -1e6, -1e4], [-1e6, 1e6, 0.0]])
    for sigma in (1e-9, 1e3):
        bound = formation.position_crb(far, [[1e6, 1e6], [0.0, 0.0]], tag_height=-1e4, range_noise_std=sigma)
        assert np.isfinite(bound).all()
        fix = formation.uwb_fix(far, np.linalg.norm(far - [0.0, 0.0, -1e4], axis=1), tag_height=-1e4,
                                range_noise_std=sigma)
        assert np.isfinite([fix["x"], fix["y"]]).all() and np.isfinite(fix["covariance"]).all()


@pytest.mark.parametrize("call, message", [
    (lambda p: formation.plan(SHORT_SCENARIO, allow_infeasible="no"), "allow_infeasible: expected True or False, not str"),
    (lambda p: formation.plan(SHORT_SCENARIO, allow_infeasible=1), "allow_infeasible: expected True or False, not int"),
    (lambda p: formation.simulate(p, allow_infeasible=None), "allow_infeasible: expected True or False, not NoneType"),
    (lambda p: formation.simulate(p, seed=1.5), "seed: expected an int, not float"),
    (lambda p: formation.simulate(p, seed="3"), "seed: expected an int, not str"),
    (lambda p: formation.simulate(p, seed=True), "seed: expected an int, not bool"),
    (lambda p: formation.simulate(p, threads=2.0), "threads: expected an int, not float"),
    (lambda p: formation.simulate(p, progress="yes"), "progress: expected a callable or None"),
    (lambda p: formation.plan(SHORT_SCENARIO, progress=1), "progress: expected a callable or None"),
    (lambda p: formation.plan(SHORT_SCENARIO, max_samples="1e6"), "max_samples: expected a number, not str"),
    (lambda p: p.reference("left", "3"), "t: expected a number or an array of numbers, not str"),
    (lambda p: p.reference("left", b"3"), "t: expected a number or an array of numbers, not bytes"),
    (lambda p: p.reference("left", ["1", "2"]), "t: expected a number or an array of numbers, not an array of str"),
    (lambda p: p.reference("left", True), "t: expected a number or an array of numbers, not bool"),
    (lambda p: p.reference("left", [True, False]), "not an array of bool"),
    (lambda p: p.reference("left", [1.0, None]), "not an array of objects"),
    (lambda p: p.reference("left", 1j), "not an array of complex"),
    (lambda p: p.write("unused-edges", report="no"), "incompatible function arguments"),
    (lambda p: formation.velocity_profile("10", 1.0, 1.0), "length: expected a number, not str"),
    (lambda p: formation.velocity_profile(10.0, True, 1.0), "max_speed: expected a number, not bool"),
    (lambda p: formation.formation_offsets("line", count=2.5), "count: expected an int, not float"),
    (lambda p: formation.formation_offsets("line", columns="3"), "columns: expected an int, not str"),
    (lambda p: formation.formation_offsets("line", side="10"), "side: expected a number, not str"),
    (lambda p: formation.formation_offsets("custom", followers=[{"name": "a", "x": "1", "y": 0.0}]),
     r"followers\[0\]\['x'\]: expected a number, not str"),
    (lambda p: formation.formation_offsets("custom", followers=[{"name": 3, "x": 1.0, "y": 0.0}]),
     r"followers\[0\]\['name'\]: expected a str, not int"),
    (lambda p: formation.uwb_fix(ANCHORS, [1.0] * 4, reject_outliers="yes"),
     "reject_outliers: expected True or False, not str"),
    (lambda p: formation.uwb_fix(ANCHORS, ["1"] * 4), "ranges: expected a number or an array of numbers"),
    (lambda p: formation.uwb_fix(ANCHORS.astype(str), [1.0] * 4), "anchors: expected a number or an array of numbers"),
    (lambda p: formation.position_crb(ANCHORS, "1,1"), "xy: expected a number or an array of numbers, not str"),
    (lambda p: formation.position_crb(ANCHORS, [1.0, 1.0], tag_height="0.3"), "tag_height: expected a number"),
    (lambda p: formation.kanayama(dict(REFERENCE, v=["1"]), [0.0], [0.0], [0.0]), r"reference\['v'\]: expected a number"),
    (lambda p: formation.kanayama(REFERENCE, [0.0], [0.0], [0.0], k_y="1"), "k_y: expected a number, not str"),
])
def test_a_wrong_type_is_a_type_error(plan, call, message):
    with pytest.raises(TypeError, match=message):
        call(plan)


def test_numpy_scalars_are_numbers(plan):
    assert formation.simulate(plan, seed=np.uint64(4), threads=np.int32(1)).seed == 4
    assert formation.plan(SHORT_SCENARIO, allow_infeasible=np.bool_(False)).robots == plan.robots
    assert formation.velocity_profile(np.float32(10.0), np.int64(1), 0.5).length == 10.0
    assert plan.reference("left", np.int16(2)) == plan.reference("left", 2.0)
    assert len(formation.formation_offsets("line", count=np.int64(3))) == 3
