"""The safety filter as a building block, against the barrier constraints computed here in NumPy."""

import numpy as np
import pytest

import formation

RNG = np.random.default_rng(20261224)
RADIUS, WHEEL_BASE, MAX_WHEEL = 0.3, 0.5, 2.5
# safety's defaults (docs/scenario-keys.md)
MARGIN, SENSING, GAIN, LOOKAHEAD, SIGMAS = 0.05, 3.0, 2.0, 0.15, 2.0


def point_and_velocity(x, y, heading, v, omega):
    c, s = np.cos(heading), np.sin(heading)
    p = np.stack([x + LOOKAHEAD * c, y + LOOKAHEAD * s], axis=-1)
    pdot = np.stack([v * c - LOOKAHEAD * omega * s, v * s + LOOKAHEAD * omega * c], axis=-1)
    return p, pdot


def test_far_apart_robots_keep_their_commands_bit_for_bit():
    x = np.arange(6) * 4.0
    y = RNG.uniform(-0.5, 0.5, 6)
    heading = RNG.uniform(-np.pi, np.pi, 6)
    v = RNG.uniform(-1, 1, 6)
    omega = RNG.uniform(-1, 1, 6)
    out = formation.safety_filter(x, y, heading, v, omega)
    assert np.array_equal(out["v"], v) and np.array_equal(out["omega"], omega)
    assert out["status"] == ["none"] * 6
    assert list(out["neighbors"]) == [0] * 6


def test_every_filtered_command_keeps_every_barrier():
    acted = 0
    for _ in range(40):
        n = int(RNG.integers(2, 9))
        x = RNG.uniform(0, 4, n)
        y = RNG.uniform(0, 4, n)
        heading = RNG.uniform(-np.pi, np.pi, n)
        v = RNG.uniform(-1, 1, n)
        omega = RNG.uniform(-2, 2, n)
        sigma = RNG.uniform(0, 0.05, n)
        out = formation.safety_filter(x, y, heading, v, omega, position_std=sigma)
        assert np.all(np.isfinite(out["v"])) and np.all(np.isfinite(out["omega"]))
        for i, status in enumerate(out["status"]):
            if status == "blocked":
                assert (out["v"][i], out["omega"][i]) == (0.0, 0.0)
            elif status == "none":
                assert (out["v"][i], out["omega"][i]) == (v[i], omega[i])
            acted += status != "none"
        # Each robot keeps its own constraints whenever one command keeps them all (else it is blocked).
        for i, status in enumerate(out["status"]):
            if status == "blocked":
                continue
            slack = min(worst_pair(x, y, heading, v, omega, out["v"], out["omega"], sigma, i, j)
                        for j in range(n) if j != i)
            assert slack >= -1e-6, (i, status)
    assert acted > 0, "no random set made the filter act"


def worst_pair(x, y, heading, v_nominal, omega_nominal, v, omega, sigma, i, j):
    """ḣ + γ·h of robot i's barrier against j (within the sensing radius), i's point velocity from its
    filtered command against j's nominal one (what j broadcasts)."""
    if np.hypot(x[i] - x[j], y[i] - y[j]) > SENSING:
        return np.inf
    p, pdot = point_and_velocity(x, y, heading, v, omega)
    _, pdot_nominal = point_and_velocity(x, y, heading, v_nominal, omega_nominal)
    d = 2 * RADIUS + MARGIN + 2 * LOOKAHEAD + SIGMAS * (sigma[i] + sigma[j])
    h = np.dot(p[i] - p[j], p[i] - p[j]) - d * d
    return 2 * np.dot(p[i] - p[j], pdot[i] - pdot_nominal[j]) + GAIN * h


def test_two_robots_driving_at_each_other_are_slowed():
    out = formation.safety_filter([0.0, 1.2], [0.0, 0.0], [0.0, np.pi], [1.0, 1.0], [0.0, 0.0])
    assert out["status"] == ["adjusted", "adjusted"]
    assert np.all(out["v"] < 1.0)
    assert list(out["neighbors"]) == [1, 1]
    # A larger margin, given as the safety key, acts sooner.
    far = formation.safety_filter([0.0, 3.0], [0.0, 0.0], [0.0, np.pi], [1.0, 1.0], [0.0, 0.0])
    assert far["status"] == ["none", "none"]
    wide = formation.safety_filter([0.0, 3.0], [0.0, 0.0], [0.0, np.pi], [1.0, 1.0], [0.0, 0.0],
                                   params={"margin": 1.5})
    assert wide["status"] == ["adjusted", "adjusted"]


@pytest.mark.parametrize("call, message", [
    (lambda: formation.safety_filter([0.0, 1.0], [0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]),
     r"safety_filter: x, y, heading, v, omega and position_std must have the same length"),
    (lambda: formation.safety_filter([0.0], [0.0], [0.0], [0.0], [0.0], params={"reach": 1.0}),
     r"safety.reach: unknown key"),
    (lambda: formation.safety_filter([0.0], [0.0], [0.0], [0.0], [0.0], params={"gain": -1.0}),
     r"safety.gain"),
    (lambda: formation.safety_filter([0.0], [0.0], [0.0], [0.0], [0.0], position_std=[-0.1]),
     r"position_std\[0\]"),
    (lambda: formation.safety_filter([np.nan], [0.0], [0.0], [0.0], [0.0]), r"x"),
    (lambda: formation.safety_filter([0.0], [0.0], [0.0], [0.0], [0.0], radius=0.0), r"radius"),
])
def test_refusals_name_the_argument(call, message):
    with pytest.raises(ValueError, match=message):
        call()


def test_the_summary_has_the_safety_section():
    run = formation.simulate(formation.plan(formation.default_scenario()))
    safety = run.summary["safety"]
    assert safety["enabled"] is True
    assert safety["interventions"] == 0
    assert run.summary["collisions"]["count"] == 0
