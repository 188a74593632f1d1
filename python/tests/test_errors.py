"""Every error a user can reach raises the documented exception, naming the key or the argument."""

import numpy as np
import pytest

import formation
from conftest import SHORT_SCENARIO


@pytest.mark.parametrize("scenario, key, message", [
    ({"leader": {"max_speed": -1}}, "leader.max_speed", "leader.max_speed: -1 must be greater than 0"),
    ({"leader": {"max_sped": 1.0}}, "leader.max_sped", 'did you mean "leader.max_speed"'),
    ({"leader": {"max_speed": "1.0"}}, "leader.max_speed", "quoted string"),
    ({"leader": {"max_speed": float("nan")}}, "leader.max_speed", "leader.max_speed"),
    ({"formation": {"count": 2.5}}, "formation.count", "formation.count"),
    ({"formation": {"shape": "hexagon"}}, "formation.shape", "formation.shape"),
    ({"uwb": {"anchors": [[0, 0, 3]]}}, "uwb.anchors", "uwb.anchors"),
    ({"leader": {"start": {"heading_deg": 130.0}}}, "leader.start.heading_deg", "leader.start.heading_deg"),
    ({"sim": {"dt": 1e-5}}, "sim.dt", "sim.dt: sampling the plan would need"),
])
def test_a_refused_scenario_names_its_key(scenario, key, message):
    with pytest.raises(formation.ScenarioError, match=message.replace("(", r"\(").replace(".", r"\.")) as error:
        formation.plan(scenario, max_samples=5e6)
    assert error.value.key == key
    assert isinstance(error.value, ValueError)


def test_a_refused_file_names_its_line(tmp_path):
    file = tmp_path / "bad.yaml"
    file.write_text("leader:\n  max_speed: 0.5\n  max_accel: -2\n")
    with pytest.raises(formation.ScenarioError, match=r"bad\.yaml:3: leader\.max_accel") as error:
        formation.plan(file)
    assert error.value.key == "leader.max_accel"
    with pytest.raises(formation.ScenarioError, match=r"bad\.yaml:3: leader\.max_accel"):
        formation.load_scenario(file)
    with pytest.raises(formation.ScenarioError, match="missing.yaml"):
        formation.plan(tmp_path / "missing.yaml")


def test_a_value_that_is_not_a_scenario_value():
    with pytest.raises(TypeError, match="must be a number"):
        formation.plan({"leader": {"max_speed": object()}})


def test_an_infeasible_plan_lists_its_violations():
    scenario = {"leader": {"max_speed": 3.0, "max_accel": 1.0}}
    with pytest.raises(formation.InfeasiblePlanError, match="the plan is refused") as error:
        formation.plan(scenario)
    assert error.value.violations and all("exceeds robot.max_wheel_speed" in v or "robot." in v
                                          for v in error.value.violations)
    plan = formation.plan(scenario, allow_infeasible=True)
    assert any(robot["violations"] for robot in plan.info["robots"])
    with pytest.raises(formation.InfeasiblePlanError):
        formation.simulate(scenario)


def test_a_run_the_scenario_cannot_make():
    scenario = dict(SHORT_SCENARIO, faults={"pushes": [{"robot": "left", "time": 1e4, "x": 0.1, "y": 0.0}]})
    with pytest.raises(formation.ScenarioError, match="faults") as error:
        formation.simulate(scenario)
    assert error.value.key.startswith("faults")


def test_bad_arguments_to_plan_and_simulate():
    plan = formation.plan(SHORT_SCENARIO)
    with pytest.raises(ValueError, match="max_samples"):
        formation.plan(SHORT_SCENARIO, max_samples=0)
    with pytest.raises(ValueError, match="seed"):
        formation.simulate(plan, seed=-1)
    with pytest.raises(ValueError, match="threads"):
        formation.simulate(plan, threads=-1)
    with pytest.raises(TypeError, match="progress: expected a callable or None"):
        formation.simulate(plan, progress=3)


def test_bad_reference_queries():
    plan = formation.plan(SHORT_SCENARIO)
    with pytest.raises(KeyError, match="robot 'nobody' is not in the plan"):
        plan.reference("nobody", 1.0)
    with pytest.raises(IndexError, match=r"robot index 3 is not in \[0, 3\)"):
        plan.reference(3, 1.0)
    with pytest.raises(TypeError, match="robot"):
        plan.reference(1.5, 1.0)
    assert plan.reference(np.int64(1), np.float32(2.0)) == plan.reference("left", 2.0)
    with pytest.raises(ValueError, match=r"t\[1\]: nan is not finite"):
        plan.reference("left", [0.0, np.nan])
    with pytest.raises(ValueError, match="1-D"):
        plan.reference("left", np.zeros((2, 2)))
    with pytest.raises(ValueError, match="limit of 10000000"):
        plan.reference("left", np.zeros(formation._core.MAX_ARRAY_ELEMENTS + 1))
    with pytest.raises(TypeError, match="t: expected a number or an array of numbers, not str"):
        plan.reference("left", "soon")


def test_an_output_folder_that_must_not_be_replaced(tmp_path):
    (tmp_path / "mine.txt").write_text("keep")
    with pytest.raises(OSError, match=str(tmp_path)):
        formation.plan(SHORT_SCENARIO).write(tmp_path)
    assert (tmp_path / "mine.txt").read_text() == "keep"


def test_bad_building_block_arguments():
    with pytest.raises(formation.ScenarioError, match="heading"):
        formation.cubic_path((0, 0, 0), (10, 0, 2.5))
    with pytest.raises(ValueError, match=r"start: expected \(x, y, heading\)"):
        formation.cubic_path((0, 0), (10, 0, 0))
    with pytest.raises(formation.ScenarioError, match="kind: a route is hermite or quintic"):
        formation.route("cubic", (0, 0, 0), (10, 0, 0))
    with pytest.raises(formation.ScenarioError, match="kind: unknown value 'spline'"):
        formation.route("spline", (0, 0, 0), (10, 0, 0))
    with pytest.raises(ValueError, match=r"via\[0\]"):
        formation.route("hermite", (0, 0, 0), (10, 0, 0), via=[(1,)])
    with pytest.raises(ValueError, match=r"via\[1\] y \(m\): 2000000\.0+ is not a finite number within ±1000000"):
        formation.route("hermite", (0, 0, 0), (10, 0, 0), via=[(1, 1), (2, 2e6)])
    with pytest.raises(ValueError, match="via: 1001 waypoints is more than the limit of 1000"):
        formation.route("hermite", (0, 0, 0), (10, 0, 0), via=[(i, 1.0) for i in range(1001)])
    with pytest.raises(ValueError, match=r"goal heading \(rad\): nan"):
        formation.cubic_path((0, 0, 0), (10, 0, float("nan")))
    with pytest.raises(ValueError, match="length: -1 must be greater than 0"):
        formation.velocity_profile(-1.0, 1.0, 1.0)
    with pytest.raises(ValueError, match="max_accel: inf is not a finite number"):
        formation.velocity_profile(1.0, 1.0, float("inf"))
    with pytest.raises(formation.ScenarioError, match="formation.shape: unknown shape 'blob'"):
        formation.formation_offsets("blob")
    with pytest.raises(formation.ScenarioError, match="formation.count"):
        formation.formation_offsets("line", count=-1)
    anchors = np.array([[0.0, 0.0, 3.0], [10.0, 0.0, 3.0], [0.0, 10.0, 3.0]])
    with pytest.raises(ValueError, match=r"anchors: expected an \(N, 3\) array"):
        formation.uwb_fix(anchors[:, :2], [1.0, 1.0, 1.0])
    with pytest.raises(ValueError, match="ranges: expected an array of shape"):
        formation.uwb_fix(anchors, [1.0, 1.0])
    with pytest.raises(ValueError, match="range_noise_std"):
        formation.uwb_fix(anchors, [1.0, 1.0, 1.0], range_noise_std=0.0)
    with pytest.raises(ValueError, match="xy: expected an array of shape"):
        formation.position_crb(anchors, [1.0, 2.0, 3.0])
    reference = {"x": [0.0], "y": [0.0], "heading": [0.0], "v": [1.0], "omega": [0.0]}
    with pytest.raises(ValueError, match="same length"):
        formation.kanayama(reference, [0.0, 1.0], [0.0, 1.0], [0.0, 1.0])
    with pytest.raises(KeyError, match="reference: no 'omega'"):
        formation.kanayama({k: v for k, v in reference.items() if k != "omega"}, [0.0], [0.0], [0.0])
    with pytest.raises(formation.ScenarioError, match="k_x"):
        formation.kanayama(reference, [0.0], [0.0], [0.0], k_x=-1.0)


def test_bad_pursuit_arguments():
    path = np.column_stack([np.linspace(0.0, 6.0, 61), np.zeros(61)])
    with pytest.raises(ValueError, match="same length"):
        formation.pure_pursuit_curvature([1.0, 2.0], [0.0])
    with pytest.raises(formation.ScenarioError, match="control.law: unknown value 'stanley'"):
        formation.pursuit(path, 0.0, 0.0, 0.0, law="stanley")
    with pytest.raises(ValueError, match="law must be pure_pursuit or regulated_pure_pursuit"):
        formation.pursuit(path, 0.0, 0.0, 0.0, law="kanayama")
    with pytest.raises(ValueError, match=r"path: expected an \(N, 2\) array"):
        formation.pursuit(path[:, :1], 0.0, 0.0, 0.0)
    with pytest.raises(ValueError, match="now: 61 is not an index of path"):
        formation.pursuit(path, 0.0, 0.0, 0.0, now=61)
    with pytest.raises(formation.ScenarioError, match="control.pursuit.lookahed_dist: unknown key"):
        formation.pursuit(path, 0.0, 0.0, 0.0, params={"lookahed_dist": 1.0})
    with pytest.raises(formation.ScenarioError,
                       match=r"control.pursuit.max_lookahead_dist: 1.8 m must be at least min_lookahead_dist \(2 m\)"):
        formation.pursuit(path, 0.0, 0.0, 0.0, params={"min_lookahead_dist": 2.0})


def test_a_table_longer_than_max_array_elements_is_refused_before_it_is_built():
    # 1101 robots for 104 s at sim.dt: 1.15e7 rows of plan.csv, within its limit, beyond an array's.
    scenario = {
        "leader": {"start": {"x": 0.0, "y": 0.0, "heading_deg": 0.0}, "goal": {"x": 100.0, "y": 0.0, "heading_deg": 0.0}},
        "formation": {"shape": "grid", "count": 1100, "columns": 34},
    }
    plan = formation.plan(scenario)
    with pytest.raises(ValueError, match=r"output\.rate: the table would hold 11451501 rows, more than "
                                         r"formation\._core\.MAX_ARRAY_ELEMENTS = 10000000 per column"):
        plan.table()
    assert formation._core.MAX_ARRAY_ELEMENTS == 10_000_000
