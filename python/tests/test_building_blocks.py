"""The building blocks, vectorised, against independent computations in NumPy."""

import math

import numpy as np
import pytest

import formation

RNG = np.random.default_rng(20261216)


def test_cubic_path_is_the_papers_polynomial():
    for _ in range(20):
        start = (RNG.uniform(-5, 5), RNG.uniform(-5, 5), RNG.uniform(-1.2, 1.2))
        goal = (start[0] + RNG.uniform(5, 50), RNG.uniform(-20, 20), RNG.uniform(-1.2, 1.2))
        path = formation.cubic_path(start, goal)
        a0, a1, a2, a3 = path.cubic_coefficients
        # Eq (2): the polynomial and its slope at both ends.
        for x, y, heading in (start, goal):
            assert a0 + a1 * x + a2 * x**2 + a3 * x**3 == pytest.approx(y, abs=1e-9)
            assert a1 + 2 * a2 * x + 3 * a3 * x**2 == pytest.approx(math.tan(heading), abs=1e-9)
        points = path.evaluate(np.linspace(0.0, path.parameter_end, 301))
        x = points["x"]
        assert np.allclose(points["y"], a0 + a1 * x + a2 * x**2 + a3 * x**3, rtol=0, atol=1e-9)
        slope = a1 + 2 * a2 * x + 3 * a3 * x**2
        second = 2 * a2 + 6 * a3 * x
        assert np.allclose(points["curvature"], second / (1 + slope**2) ** 1.5, rtol=1e-9, atol=1e-12)
        assert np.allclose(points["heading"], np.arctan(slope), rtol=0, atol=1e-12)
        # Eq (4): the arc length, by a fine trapezoid rule over x.
        xs = np.linspace(start[0], goal[0], 200001)
        integrand = np.sqrt(1 + (a1 + 2 * a2 * xs + 3 * a3 * xs**2) ** 2)
        assert path.length == pytest.approx(np.trapz(integrand, xs), rel=1e-8)


def test_arc_length_and_its_inverse():
    path = formation.route("quintic", (0, 0, 0), (20, 5, math.pi / 2), via=[(8, -3), (14, 2, 0.5)])
    s = np.sort(RNG.uniform(0.0, path.length, 500))
    u = path.parameter_at(s)
    assert np.allclose(path.arc_length(u), s, rtol=0, atol=1e-9)
    at = path.at_arc_length(s)
    direct = path.evaluate(u)
    for key in ("x", "y", "heading", "curvature"):
        assert np.array_equal(at[key], direct[key]), key


def test_route_passes_its_poses():
    start, goal = (0.0, 0.0, 0.3), (30.0, 10.0, -0.4)
    for kind in ("hermite", "quintic"):
        path = formation.route(kind, start, goal, via=[(15.0, 12.0, 0.0)])
        ends = path.evaluate([0.0, 1.0, path.parameter_end])
        for i, (x, y, heading) in enumerate((start, (15.0, 12.0, 0.0), goal)):
            assert ends["x"][i] == pytest.approx(x, abs=1e-12) and ends["y"][i] == pytest.approx(y, abs=1e-12)
            assert ends["heading"][i] == pytest.approx(heading, abs=1e-12)
        if kind == "quintic":
            assert ends["curvature"][0] == pytest.approx(0.0, abs=1e-12)


def trapezoid(t, length, v_max, a_max):
    # The profile in closed form: accelerate, cruise, decelerate; triangular when too short to cruise.
    peak = min(v_max, math.sqrt(length * a_max))
    t1 = peak / a_max
    t2 = t1 + (length - peak * t1) / peak
    total = t2 + t1
    t = np.clip(t, 0.0, total)
    s = np.where(t < t1, 0.5 * a_max * t**2,
                 np.where(t < t2, 0.5 * a_max * t1**2 + peak * (t - t1),
                          length - 0.5 * a_max * (total - t) ** 2))
    v = np.where(t < t1, a_max * t, np.where(t < t2, peak, a_max * (total - t)))
    return s, v, total


def test_velocity_profile_is_the_trapezoid():
    for length, v_max, a_max in ((199.0, 1.0, 0.25), (2.0, 1.0, 0.25), (50.0, 3.0, 2.0)):
        profile = formation.velocity_profile(length, v_max, a_max)
        t = np.linspace(-1.0, profile.duration + 1.0, 2001)
        s, v, total = trapezoid(t, length, v_max, a_max)
        assert profile.duration == pytest.approx(total, rel=1e-12)
        samples = profile.at(t)
        assert np.allclose(samples["s"], s, rtol=0, atol=1e-9)
        assert np.allclose(samples["v"], v, rtol=0, atol=1e-9)
        assert profile.kind == ("triangular" if length < v_max**2 / a_max else "trapezoidal")
        distances = np.linspace(0.0, length, 777)
        assert np.allclose(profile.at(profile.time_at(distances))["s"], distances, rtol=0, atol=1e-9)


def test_triangle_offsets_are_an_equilateral_triangle():
    side = 7.5
    offsets = {o["name"]: o for o in formation.formation_offsets("triangle", side=side)}
    assert set(offsets) == {"left", "right"}
    corners = [np.zeros(2)] + [np.array([offsets[n]["x"], offsets[n]["y"]]) for n in ("left", "right")]
    for i in range(3):
        assert np.linalg.norm(corners[i] - corners[(i + 1) % 3]) == pytest.approx(side, abs=1e-12)
    assert offsets["left"]["y"] > 0 > offsets["right"]["y"] and offsets["left"]["x"] < 0


def test_line_column_and_custom_offsets():
    line = formation.formation_offsets("line", spacing=2.0, count=4)
    assert sorted(abs(o["y"]) for o in line) == [2.0, 2.0, 4.0, 4.0] and all(o["x"] == 0 for o in line)
    column = formation.formation_offsets("column", spacing=3.0, count=3)
    assert [(o["x"], o["y"], o["parent"]) for o in column] == [(-3.0, 0.0, "leader"), (-6.0, 0.0, "leader"),
                                                                 (-9.0, 0.0, "leader")]
    custom = formation.formation_offsets("custom", followers=[{"name": "a", "x": -1.0, "y": 2.0},
                                                              {"name": "b", "x": -1.0, "y": 0.0, "parent": "a"}])
    assert custom == [{"name": "a", "parent": "leader", "x": -1.0, "y": 2.0},
                      {"name": "b", "parent": "a", "x": -1.0, "y": 0.0}]


ANCHORS = np.array([[-20.0, -65.0, 3.0], [120.0, -65.0, 3.0], [120.0, 55.0, 3.0], [-20.0, 55.0, 3.0]])


def ranges_to(points, tag_height=0.3):
    tags = np.column_stack([points, np.full(len(points), tag_height)])
    return np.linalg.norm(tags[:, None, :] - ANCHORS[None, :, :], axis=2)


def test_uwb_fix_of_exact_ranges_is_the_position():
    points = RNG.uniform([-10, -50], [110, 45], size=(200, 2))
    ranges = ranges_to(points)
    ranges[::3, 1] = np.nan  # a lost range: three anchors still fix the position
    fix = formation.uwb_fix(ANCHORS, ranges)
    assert np.allclose(fix["x"], points[:, 0], rtol=0, atol=1e-6)
    assert np.allclose(fix["y"], points[:, 1], rtol=0, atol=1e-6)
    assert fix["status"] == ["ok"] * 200
    assert list(fix["ranges_used"][:3]) == [3, 4, 4]
    one = formation.uwb_fix(ANCHORS, ranges[1])
    assert one["x"] == fix["x"][1] and np.array_equal(one["covariance"], fix["covariance"][1])
    assert formation.uwb_fix(ANCHORS, [1.0, np.nan, np.nan, 2.0])["status"] == "too_few_ranges"


def test_uwb_fix_noise_meets_the_cramer_rao_bound():
    sigma, point = 0.1, np.array([40.0, -5.0])
    noisy = ranges_to(np.tile(point, (4000, 1))) + RNG.normal(0.0, sigma, (4000, 4))
    fix = formation.uwb_fix(ANCHORS, noisy, range_noise_std=sigma, reject_outliers=False)
    errors = np.column_stack([fix["x"], fix["y"]]) - point
    bound = formation.position_crb(ANCHORS, point, range_noise_std=sigma)
    assert np.trace(np.cov(errors.T)) == pytest.approx(np.trace(bound), rel=0.1)


def test_position_crb_is_the_inverse_fisher_information():
    points = RNG.uniform([-10, -50], [110, 45], size=(100, 2))
    sigma = 0.07
    bounds = formation.position_crb(ANCHORS, points, tag_height=0.3, range_noise_std=sigma)
    assert bounds.shape == (100, 2, 2)
    for point, bound in zip(points, bounds):
        difference = np.append(point, 0.3) - ANCHORS
        units = difference / np.linalg.norm(difference, axis=1)[:, None]
        information = units[:, :2].T @ units[:, :2] / sigma**2
        assert np.allclose(bound, np.linalg.inv(information), rtol=1e-10, atol=0)


def test_kanayama_is_the_law():
    n = 1000
    reference = {"x": RNG.normal(size=n), "y": RNG.normal(size=n), "heading": RNG.uniform(-3, 3, n),
                 "v": RNG.uniform(0, 2, n), "omega": RNG.normal(size=n)}
    x, y, heading = RNG.normal(size=n), RNG.normal(size=n), RNG.uniform(-3, 3, n)
    k_x, k_y, k_theta = 1.3, 0.7, 2.1
    command = formation.kanayama(reference, x, y, heading, k_x=k_x, k_y=k_y, k_theta=k_theta)
    dx, dy = reference["x"] - x, reference["y"] - y
    e_x = np.cos(heading) * dx + np.sin(heading) * dy
    e_y = -np.sin(heading) * dx + np.cos(heading) * dy
    e_theta = np.angle(np.exp(1j * (reference["heading"] - heading)))
    assert np.allclose(command["v"], reference["v"] * np.cos(e_theta) + k_x * e_x, rtol=0, atol=1e-12)
    assert np.allclose(command["omega"], reference["omega"] + reference["v"] * (k_y * e_y + k_theta * np.sin(e_theta)),
                       rtol=0, atol=1e-12)


def test_pure_pursuit_curvature_is_two_sin_alpha_over_l():
    length = RNG.uniform(0.1, 10.0, 1000)
    alpha = RNG.uniform(-math.pi, math.pi, 1000)
    kappa = formation.pure_pursuit_curvature(length * np.cos(alpha), length * np.sin(alpha))
    assert np.allclose(kappa, 2 * np.sin(alpha) / length, rtol=1e-12, atol=1e-12)
    assert formation.pure_pursuit_curvature(0.0, 0.0)[0] == 0.0


def test_pursuit_keeps_schedule_and_turns_in_place():
    path = np.column_stack([np.linspace(0.0, 6.0, 61), np.zeros(61)])
    behind = formation.pursuit(path, 1.5, 0.0, 0.0, law="pure_pursuit", now=20, reference_speed=0.8, speed=0.8,
                               params={"along_track_gain": 0.5})
    assert behind["along_error"] == pytest.approx(0.5, abs=1e-12)
    assert behind["v"] == pytest.approx(0.8 + 0.5 * 0.5, abs=1e-12)
    assert behind["lookahead"] == pytest.approx((1.5 + 1.2, 0.0), abs=1e-12)
    facing_back = formation.pursuit(path, 2.0, 0.01, math.pi, now=20, reference_speed=1.0, speed=1.0)
    assert facing_back["rotating"] and facing_back["v"] == 0.0
    assert abs(facing_back["omega"]) == pytest.approx(1.8)
    off = formation.pursuit(path, 2.0, 0.01, math.pi, now=20, reference_speed=1.0, params={"use_rotate_to_heading": False})
    assert not off["rotating"]


def test_a_run_under_a_pursuit_law_writes_its_lookahead_points():
    scenario = formation.default_scenario()
    scenario["sim"]["duration"] = 5.0
    scenario["control"]["law"] = "regulated_pure_pursuit"
    table = formation.simulate(scenario).table()
    leader = table["robot"] == "leader"
    ahead = np.hypot(table["x_look"][leader] - table["x"][leader], table["y_look"][leader] - table["y"][leader])
    assert np.all(ahead[1:] > 0.5) and np.all(ahead < 2.0)
    scenario["control"]["law"] = "kanayama"
    assert "x_look" not in formation.simulate(scenario).table()
