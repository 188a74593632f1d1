"""Shared fixtures: the `formation` command built beside the module, and small scenarios."""

import csv
import os
import pathlib
import subprocess

import numpy as np
import pytest


def pytest_configure(config):
    config.addinivalue_line("markers", "slow: long loops (run as their own CTest test)")


@pytest.fixture(scope="session")
def executable() -> str:
    path = os.environ.get("FORMATION_EXECUTABLE")
    if not path:
        pytest.fail("FORMATION_EXECUTABLE is not set: run the tests through CTest")
    return path


@pytest.fixture(scope="session")
def source_dir() -> pathlib.Path:
    return pathlib.Path(os.environ.get("FORMATION_SOURCE_DIR", pathlib.Path(__file__).parents[2]))


@pytest.fixture(scope="session")
def command(executable):
    """Runs `formation ARGS...` and returns its output folder's files as {name: bytes}."""

    def run(args, out_dir):
        subprocess.run([executable, *args, "--out", str(out_dir)], check=True, capture_output=True)
        return {path.name: path.read_bytes() for path in pathlib.Path(out_dir).iterdir()}

    return run


def read_csv_columns(path):
    """A result CSV as columns: text columns as str arrays, the others parsed by Python's float()."""
    with open(path, newline="") as file:
        rows = list(csv.reader(file))
    header, body = rows[0], rows[1:]
    columns = {}
    for index, name in enumerate(header):
        values = [row[index] for row in body]
        columns[name] = np.array(values) if name in ("robot", "status") else np.array([float(v) for v in values])
    return columns


SHORT_SCENARIO = {
    "leader": {"start": {"x": 0.0, "y": 0.0, "heading_deg": 0.0}, "goal": {"x": 6.0, "y": 1.0, "heading_deg": 10.0}},
    "formation": {"side": 2.0},
    "robot": {"min_separation": 0.5},
    "sim": {"dt": 0.05, "settle_time": 2.0},
}
