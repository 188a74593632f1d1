"""formation.simulate and Run: the command's run, byte for byte and bit for bit; seeds; progress; the GIL."""

import json
import pathlib
import sys
import threading
import time

import numpy as np
import pytest

import formation
from conftest import SHORT_SCENARIO, read_csv_columns


@pytest.fixture(scope="module")
def default_run():
    return formation.simulate()


def test_files_equal_the_commands_byte_for_byte(tmp_path, command, default_run):
    expected = command(["run"], tmp_path / "cli")
    written = default_run.write(tmp_path / "py")
    assert sorted(pathlib.Path(p).name for p in written) == sorted(n for n in expected if not n.startswith("."))
    for name, data in expected.items():
        assert (tmp_path / "py" / name).read_bytes() == data, name
    table = default_run.table()
    expected_columns = read_csv_columns(tmp_path / "cli" / "robots.csv")
    assert list(table) == list(expected_columns)
    for name, column in expected_columns.items():
        assert np.array_equal(table[name], column), name
    assert default_run.summary == json.loads((tmp_path / "cli" / "summary.json").read_text())


def test_seed_is_the_scenarios_sim_seed(tmp_path, command):
    file = tmp_path / "seeded.yaml"
    scenario = dict(SHORT_SCENARIO, sim=dict(SHORT_SCENARIO["sim"], seed=7))
    file.write_text(json.dumps(scenario))
    expected = command(["run", str(file), "--no-report"], tmp_path / "cli")
    run = formation.simulate(formation.plan(SHORT_SCENARIO), seed=7)
    assert run.seed == 7
    run.write(tmp_path / "py", report=False)
    assert (tmp_path / "py" / "robots.csv").read_bytes() == expected["robots.csv"]
    other = formation.simulate(formation.plan(SHORT_SCENARIO), seed=8)
    assert not np.array_equal(other.table()["x_est"], run.table()["x_est"])


def test_a_plan_is_shared_by_its_runs_and_outlives_nothing():
    plan = formation.plan(SHORT_SCENARIO)
    first = formation.simulate(plan, seed=3)
    del plan
    assert first.plan.robots == ["leader", "left", "right"]
    again = formation.simulate(first.plan, seed=3)
    assert np.array_equal(first.table()["x"], again.table()["x"])


def test_threads_do_not_change_the_run():
    scenario = dict(SHORT_SCENARIO, formation={"shape": "grid", "count": 70, "columns": 10, "spacing": 2.0})
    plan = formation.plan(scenario)
    one, two = (formation.simulate(plan, threads=n).table() for n in (1, 2))
    for name in one:
        assert np.array_equal(one[name], two[name]), name


def test_progress_runs_from_zero_to_one_in_order():
    fractions = []
    formation.simulate(SHORT_SCENARIO, progress=fractions.append)
    assert fractions[0] == 0.0 and fractions[-1] == 1.0
    assert all(a <= b for a, b in zip(fractions, fractions[1:]))


def test_an_error_in_progress_stops_the_run():
    class Stop(Exception):
        pass

    def stop_halfway(fraction):
        if fraction > 0.5:
            raise Stop("stopped")

    with pytest.raises(Stop, match="stopped"):
        formation.simulate(SHORT_SCENARIO, progress=stop_halfway)


def test_simulate_releases_the_gil():
    # With the GIL held for the call, the other thread could not run until it returned (the switch interval
    # is longer than the call); released, it loops all along.
    plan = formation.plan()
    count = 0
    stop = threading.Event()
    started = threading.Event()

    def spin():
        nonlocal count
        started.set()
        while not stop.is_set():
            count += 1
            time.sleep(0)  # gives the GIL back each turn

    previous = sys.getswitchinterval()
    sys.setswitchinterval(30.0)
    thread = threading.Thread(target=spin)
    try:
        thread.start()
        started.wait()
        before = count
        formation.simulate(plan)
        during = count - before
    finally:
        stop.set()
        thread.join()
        sys.setswitchinterval(previous)
    assert during > 100
