"""formation.localize: the replay of `formation localize` from paths and from arrays, on the committed
excerpt of the CUHK-SZ planar UWB data set (tests/data/uwb-cuhk-planar, MIT licence)."""

import json
import subprocess

import numpy as np
import pytest

import formation


@pytest.fixture(scope="module")
def data(source_dir):
    return source_dir / "tests" / "data" / "uwb-cuhk-planar"


@pytest.fixture(scope="module")
def t1(source_dir):
    return source_dir / "examples" / "uwb-cuhk" / "t1.yaml"


def test_paths_and_arrays_give_the_command_s_files(data, t1, executable, tmp_path):
    from_paths = formation.localize(t1, ranges=data / "ranges_t1.csv", truth=data / "truth_t1.csv",
                                    out_dir=tmp_path / "py")
    ranges = np.genfromtxt(data / "ranges_t1.csv", delimiter=",", skip_header=1)
    truth = np.genfromtxt(data / "truth_t1.csv", delimiter=",", skip_header=1)
    from_arrays = formation.localize(formation.load_scenario(t1), ranges=ranges, truth=truth)
    assert from_arrays["summary"] == from_paths["summary"]
    for column in ("t", "x", "y", "heading", "xx", "xy", "yy"):
        np.testing.assert_array_equal(from_arrays["estimate"][column], from_paths["estimate"][column])
    assert from_paths["summary"]["truth"]["position_rmse"] < 0.14

    subprocess.run([executable, "localize", str(t1), "--ranges", str(data / "ranges_t1.csv"), "--truth",
                    str(data / "truth_t1.csv"), "--out", str(tmp_path / "cli")], check=True, capture_output=True)
    for name in ("estimate.csv", "summary.json"):
        assert (tmp_path / "py" / name).read_bytes() == (tmp_path / "cli" / name).read_bytes()
    assert json.loads((tmp_path / "py" / "summary.json").read_text()) == from_paths["summary"]


def test_refuses_a_bad_log(data, t1):
    with pytest.raises(ValueError, match=r"^ranges\[1\]: anchor: 8 is not an anchor index of uwb.anchors \(8 of them\)$"):
        formation.localize(t1, ranges=[[0.0, 1, 2.0], [0.1, 8, 2.0]])
    with pytest.raises(ValueError, match=r"^ranges\[1\]: t is before the previous row's"):
        formation.localize(t1, ranges=[[1.0, 1, 2.0], [0.5, 1, 2.0]])
    with pytest.raises(ValueError, match=r"^ranges: expected a path or an \(N, k\) array"):
        formation.localize(t1, ranges=[1.0, 2.0])
    with pytest.raises(ValueError, match=r"^odometry\[0\]: column 1 is not finite$"):
        formation.localize(t1, ranges=data / "ranges_t1.csv", odometry=[[0.0, np.nan, 0.0]])
    with pytest.raises(ValueError, match=r"cannot be read"):
        formation.localize(t1, ranges=data / "missing.csv")
    with pytest.raises(formation.ScenarioError, match="ekf.update"):
        formation.localize({"uwb": {"estimate_bias": True}}, ranges=[[0.0, 1, 2.0]])


def test_a_recording_replays_the_run_s_estimates(executable, tmp_path):
    """recording=: the measurements of `run --record` (a build with the DDS runtime) give the run's estimates."""
    yaml = tmp_path / "s.yaml"
    yaml.write_text("leader:\n  goal: {x: 20.0, y: 5.0, heading_deg: 20.0}\n")
    done = subprocess.run([executable, "run", str(yaml), "--record", str(tmp_path / "run.mcap"), "--out",
                           str(tmp_path / "run"), "--no-report"], capture_output=True, text=True)
    if done.returncode != 0 and "--record" in done.stderr:
        pytest.skip("formation was built without the DDS runtime: no --record")
    assert done.returncode == 0, done.stderr
    replay = formation.localize(yaml, recording=tmp_path / "run.mcap", robot="left")
    assert replay["summary"]["robot"] == "left"
    run = np.genfromtxt(tmp_path / "run" / "robots.csv", delimiter=",", names=True, dtype=None, encoding="utf-8")
    left = run[run["robot"] == "left"]
    at = np.searchsorted(left["t"], replay["estimate"]["t"])
    np.testing.assert_array_equal(left["t"][at], replay["estimate"]["t"])
    # JointState carries rad/s: at the default wheel radius (0.1 m) the wheel speeds come back within a
    # rounding, and the estimates within 1e-15 m (bit for bit at a radius that is a power of two).
    np.testing.assert_allclose(left["x_est"][at], replay["estimate"]["x"], rtol=0, atol=1e-12)
    np.testing.assert_allclose(left["y_est"][at], replay["estimate"]["y"], rtol=0, atol=1e-12)
    with pytest.raises(ValueError, match=r"run.mcap: no robot nobody in the recording \(it holds leader, left, right\)$"):
        formation.localize(yaml, recording=tmp_path / "run.mcap", robot="nobody")
    with pytest.raises(ValueError, match=r"s.yaml: offset 0: the file ends inside the magic|s.yaml: offset 0: not an MCAP"):
        formation.localize(yaml, recording=yaml)
    with pytest.raises(TypeError, match="ranges or recording"):
        formation.localize(yaml, ranges=[[0.0, 1, 2.0]], recording=tmp_path / "run.mcap")
