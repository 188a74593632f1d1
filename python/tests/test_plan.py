"""formation.plan and Plan: the same plan as the command, its files byte for byte, its values bit for bit."""

import os
import pathlib

import numpy as np
import pytest

import formation
from conftest import SHORT_SCENARIO, read_csv_columns

REFERENCE_FIELDS = ["x", "y", "heading", "v", "omega", "curvature", "v_left", "v_right", "accel"]


def test_default_scenario_is_the_default_plan():
    assert formation.plan(formation.default_scenario()).info == formation.plan().info


def test_every_example_reads_back_as_the_same_scenario(source_dir):
    for file in sorted((source_dir / "examples").glob("*.yaml")):
        as_dict = formation.load_scenario(file)
        assert formation.plan(as_dict, allow_infeasible=True).info == formation.plan(file, allow_infeasible=True).info, file
        assert formation.load_scenario(str(file)) == as_dict


def test_files_equal_the_commands_byte_for_byte(tmp_path, command, source_dir):
    expected = command(["plan"], tmp_path / "cli")
    written = formation.plan().write(tmp_path / "py")
    assert sorted(pathlib.Path(p).name for p in written) == sorted(n for n in expected if not n.startswith("."))
    for name, data in expected.items():
        assert (tmp_path / "py" / name).read_bytes() == data, name
    example = source_dir / "examples" / "tree_column.yaml"
    expected = command(["plan", str(example), "--no-report"], tmp_path / "cli2")
    formation.plan(example).write(tmp_path / "py2", report=False)
    assert {p.name: p.read_bytes() for p in (tmp_path / "py2").iterdir()} == expected


def test_table_equals_plan_csv_to_the_last_bit(tmp_path, command):
    command(["plan", "--no-report"], tmp_path)
    expected = read_csv_columns(tmp_path / "plan.csv")
    table = formation.plan().table()
    assert list(table) == list(expected)
    for name, column in expected.items():
        assert table[name].dtype == column.dtype, name
        assert np.array_equal(table[name], column), name


def test_reference_equals_the_sampled_table():
    # The table's sampler warm-starts its arc-length inversion, reference() inverts exactly: the same to
    # 1e-12 m of arc length, so to a relative 1e-9 in every field.
    plan = formation.plan()
    table = plan.table()
    for robot in plan.robots:
        rows = table["robot"] == robot
        reference = plan.reference(robot, table["t"][rows])
        for field in REFERENCE_FIELDS:
            assert np.allclose(reference[field], table[field][rows], rtol=1e-9, atol=1e-9), (robot, field)
    assert np.array_equal(plan.times, table["t"][table["robot"] == "leader"])


def test_reference_of_a_float_is_floats_and_equals_the_array_call():
    plan = formation.plan()
    rng = np.random.default_rng(5)
    times = rng.uniform(0.0, plan.duration * 1.2, 50)
    arrays = plan.reference(2, times)
    for i in (0, 17, 49):
        one = plan.reference("right", float(times[i]))
        for field in REFERENCE_FIELDS:
            assert isinstance(one[field], float)
            assert one[field] == arrays[field][i]


def test_reference_holds_the_goal_after_the_end():
    plan = formation.plan(SHORT_SCENARIO)
    end = plan.reference("left", plan.duration)
    after = plan.reference("left", plan.duration + 100.0)
    assert (after["x"], after["y"], after["heading"]) == (end["x"], end["y"], end["heading"])
    assert after["v"] == 0.0 and after["omega"] == 0.0


def test_triangle_offsets_hold_along_the_plan():
    # The followers stay at the triangle's corners in the leader's frame (eq 15-21), at every time.
    plan = formation.plan()
    t = np.linspace(0.0, plan.duration, 997)
    leader, left, right = (plan.reference(r, t) for r in ("leader", "left", "right"))
    side = formation.default_scenario()["formation"]["side"]
    for follower in (left, right):
        assert np.allclose(np.hypot(follower["x"] - leader["x"], follower["y"] - leader["y"]), side, rtol=0, atol=1e-9)
    assert np.allclose(np.hypot(left["x"] - right["x"], left["y"] - right["y"]), side, rtol=0, atol=1e-9)


def test_info_has_what_plan_json_holds(tmp_path, command):
    import json
    command(["plan", "--no-report"], tmp_path)
    assert formation.plan().info == json.loads((tmp_path / "plan.json").read_text())


def test_numpy_values_in_a_scenario_dict():
    scenario = {"leader": {"max_speed": np.float64(0.8)}, "formation": {"count": np.int64(3), "shape": "line"}}
    plan = formation.plan(scenario)
    assert len(plan.robots) == 4
    assert plan.info == formation.plan({"leader": {"max_speed": 0.8}, "formation": {"count": 3, "shape": "line"}}).info


def test_progress_reports_fractions_of_each_pass():
    fractions = []
    formation.plan(progress=fractions.append)
    assert fractions and all(0.0 <= f <= 1.0 for f in fractions)
    assert max(fractions) >= 0.9


def test_auto_finds_a_route_round_the_obstacles():
    # A rock on the straight way: the route goes round it, every robot clear, through the corners it found.
    rock = {"circle": {"x": 50.0, "y": 0.0, "radius": 6.0}, "name": "rock"}
    scenario = {"sim": {"dt": 0.05}, "leader": {"path": "auto", "goal": {"x": 100.0, "y": 0.0, "heading_deg": 0.0},
                                                "start": {"heading_deg": 0.0}, "time_scaling": "auto"},
                "obstacles": [rock]}
    plan = formation.plan(scenario)
    assert plan.info["path"]["kind"] == "quintic" and plan.info["path"]["segments"] > 1
    assert plan.info["feasible"]
    for name in plan.robots:
        assert plan.clearance(name, plan.times).min() >= 0.0
        ref = plan.reference(name, plan.times)
        assert np.all(np.hypot(ref["x"] - 50.0, ref["y"]) >= 6.0 + 0.3)
    with pytest.raises(formation.ScenarioError, match=r"leader\.path: auto: no route from \[0, 0\] to \[100, 0\]"):
        wall = {"polygon": [[40.0, -200.0], [45.0, -200.0], [45.0, 200.0], [40.0, 200.0]], "name": "wall"}
        formation.plan({**scenario, "obstacles": [wall], "arena": {"min": [-30.0, -150.0], "max": [130.0, 150.0]}})


def test_a_path_like_scenario(tmp_path):
    file = tmp_path / "s.yaml"
    file.write_text("leader:\n  max_speed: 0.8\n")
    assert formation.plan(file).info == formation.plan(os.fspath(file)).info == formation.plan({"leader": {"max_speed": 0.8}}).info


def test_obstacles_in_a_dict_and_the_clearance_over_time():
    rock = {"circle": {"x": 50.0, "y": 30.0, "radius": 2.0}, "name": "rock"}
    wall = {"polygon": [[20.0, 20.0], [30.0, 20.0], [30.0, 30.0], [20.0, 30.0]]}
    scenario = {"sim": {"dt": 0.05}, "obstacles": [rock, wall], "arena": {"min": [-30.0, -80.0], "max": [130.0, 70.0]}}
    plan = formation.plan(scenario)
    for index, name in enumerate(plan.robots):
        least = plan.info["robots"][index]["clearance"]
        clearance = plan.clearance(name, plan.times)
        assert clearance.shape == plan.times.shape
        # plan.json's least clearance is the least over the plan's samples, at its time.
        assert clearance.min() == pytest.approx(least["clearance_m"], abs=1e-9)
        assert plan.clearance(name, least["time_s"]) == pytest.approx(least["clearance_m"], abs=1e-9)
        # Against every obstacle: the footprint's room to the rock, computed here.
        ref = plan.reference(name, plan.times)
        to_rock = np.hypot(ref["x"] - 50.0, ref["y"] - 30.0) - 2.0 - 0.3
        assert np.all(clearance <= to_rock + 1e-12)
    assert isinstance(plan.clearance(0, 1.0), float)
    assert np.isinf(formation.plan({"sim": {"dt": 0.05}}).clearance("left", [0.0, 1.0])).all()
    with pytest.raises(formation.ScenarioError, match=r"obstacles\[0\]\.circle\.radius: -1 must be greater than 0"):
        formation.plan({"obstacles": [{"circle": {"x": 0.0, "y": 0.0, "radius": -1.0}}]})
    with pytest.raises(formation.InfeasiblePlanError, match="comes within .* m of rock"):
        formation.plan({"sim": {"dt": 0.05}, "obstacles": [{"circle": {"x": 41.7, "y": -34.2, "radius": 1.0},
                                                            "name": "rock"}]})


def test_transitions_in_a_dict_narrow_the_formation_and_come_back():
    scenario = {"sim": {"dt": 0.05},
                "formation": {"transitions": [{"at_s": 30.0, "shape": "column"}, {"at_s": 70.0, "shape": "formation"}]}}
    plan = formation.plan(scenario)
    transitions = plan.info["transitions"]
    assert [t["shape"] for t in transitions] == ["column", "formation"]
    assert transitions[0]["at_s_m"] == pytest.approx(30.0)
    middle = 0.5 * (transitions[0]["end_s"] + transitions[1]["start_s"])
    ref = {name: plan.reference(name, [middle]) for name in plan.robots}
    heading = ref["leader"]["heading"][0]
    for name in ("left", "right"):
        # In the column every follower is on the leader's axis, behind it.
        dx, dy = ref[name]["x"][0] - ref["leader"]["x"][0], ref[name]["y"][0] - ref["leader"]["y"][0]
        assert abs(-np.sin(heading) * dx + np.cos(heading) * dy) < 1e-6
        assert np.cos(heading) * dx + np.sin(heading) * dy < -1.0
    with pytest.raises(formation.ScenarioError, match=r"formation\.transitions\[0\]\.shape: \"zigzag\" is not a shape"):
        formation.plan({"formation": {"transitions": [{"at_s": 30.0, "shape": "zigzag"}]}})
    with pytest.raises(formation.ScenarioError, match=r"formation\.transitions\[1\]: the transition starts"):
        formation.plan({"formation": {"transitions": [{"at_s": 30.0, "shape": "column"}, {"at_s": 31.0, "shape": "line"}]}})
