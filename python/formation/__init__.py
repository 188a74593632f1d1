"""Leader-follower formation control of differential-drive robots with UWB localization.

Plan a leader's path and every follower's reference, simulate the formation in closed loop, and call the
library's building blocks directly, from Python and NumPy. SI units throughout (m, s, rad, m/s, rad/s);
frames follow REP 103 (x forward, y left, angles counter-clockwise). A scenario dict has the keys of a
scenario file (``formation scenario`` prints them), angles there in degrees under their ``_deg`` keys.

    import formation
    plan = formation.plan(formation.default_scenario())
    run = formation.simulate(plan, seed=3)
    print(run.summary["formation_rms_error_m"])
    run.write("out")            # the files of `formation run`
"""

from __future__ import annotations

import json
import numbers
import operator
import os
from typing import Any, Callable, Mapping, Optional, Sequence, Union

from . import _core
from ._core import InfeasiblePlanError, Path, Plan, Run, ScenarioError, VelocityProfile

__all__ = [
    "InfeasiblePlanError", "Path", "Plan", "Run", "ScenarioError", "VelocityProfile",
    "cubic_path", "default_scenario", "formation_offsets", "kanayama", "load_scenario", "localize", "plan",
    "position_crb", "pure_pursuit_curvature", "pursuit", "route", "safety_filter", "simulate", "uwb_fix",
    "velocity_profile",
]

__version__ = "0.1.0"

ScenarioLike = Union[Mapping[str, Any], str, "os.PathLike[str]", None]
Progress = Optional[Callable[[float], Any]]

# The building blocks' defaults are the core's (the parameter structs' member initialisers), read once here.
_DEFAULTS = _core.default_scenario()
_FORMATION = _DEFAULTS["formation"]
_UWB = _DEFAULTS["uwb"]
_CONTROL = _DEFAULTS["control"]
_ROBOT = _DEFAULTS["robot"]


# The arguments' types, checked as the C++ parameters' are: a flag is a bool, a count an int, a quantity a
# real number. Python would otherwise take "no" as True, 1.5 as 1 and "3" as 3.
def _flag(value: Any, name: str) -> bool:
    if isinstance(value, bool) or type(value).__name__ == "bool_":
        return bool(value)
    raise TypeError(f"{name}: expected True or False, not {type(value).__name__}")


def _integer(value: Any, name: str, low: int = -(2**31), high: int = 2**31 - 1) -> int:
    if not isinstance(value, bool) and type(value).__name__ != "bool_":
        try:
            number = operator.index(value)
        except TypeError:
            pass
        else:
            if not low <= number <= high:
                raise ValueError(f"{name}: {number} is not in [{low}, {high}]")
            return number
    raise TypeError(f"{name}: expected an int, not {type(value).__name__}")


def _real(value: Any, name: str) -> float:
    if isinstance(value, numbers.Real) and not isinstance(value, bool) and type(value).__name__ != "bool_":
        try:
            return float(value)
        except OverflowError:
            raise ValueError(f"{name}: {value} is beyond the range of a float") from None
    raise TypeError(f"{name}: expected a number, not {type(value).__name__}")


def default_scenario() -> dict:
    """The default scenario (the paper's setting) as nested dicts, with the keys of a scenario file."""
    return _core.default_scenario()


def load_scenario(path: Union[str, "os.PathLike[str]"]) -> dict:
    """A scenario file, validated, as nested dicts; every key is present, defaults filled in.

    Raises ScenarioError (``file:line: key: what``) for a file that cannot be used."""
    return _core.load_scenario(os.fspath(path))


def _json_value(value: Any) -> Any:
    # NumPy scalars and arrays in a scenario dict are written as the numbers they hold.
    if hasattr(value, "tolist"):
        return value.tolist()
    raise TypeError(f"a scenario value must be a number, a string, a bool, a list or a dict, not {type(value).__name__}")


def plan(scenario: ScenarioLike = None, *, allow_infeasible: bool = False,
         max_samples: float = _core.DEFAULT_MAX_SAMPLES, progress: Progress = None) -> Plan:
    """Plans every robot's reference: the leader's path and velocity profile, the followers' offsets.

    scenario: a dict with a scenario file's keys (validated exactly as a file is), a path to a YAML file,
        or None for the default scenario.
    allow_infeasible: return a plan that breaks a wheel limit or the minimum separation instead of raising.
    max_samples: the work budget, robot-samples (as ``--max-samples``).
    progress: called with the fraction done, in [0, 1], of each pass over the samples.

    Raises ScenarioError naming the dotted key (``leader.max_speed: -1 must be greater than 0``) and
    InfeasiblePlanError listing the violations. Releases the GIL while it plans."""
    allow_infeasible = _flag(allow_infeasible, "allow_infeasible")
    max_samples = _real(max_samples, "max_samples")
    if scenario is None:
        return _core.plan_default(allow_infeasible, max_samples, progress)
    if isinstance(scenario, Mapping):
        text = json.dumps(scenario, allow_nan=True, default=_json_value)
        return _core.plan_from_text(text, allow_infeasible, max_samples, progress)
    return _core.plan_from_file(os.fspath(scenario), allow_infeasible, max_samples, progress)


def simulate(plan_or_scenario: Union[Plan, ScenarioLike] = None, *, seed: Optional[int] = None,
             progress: Progress = None, threads: int = 0, allow_infeasible: bool = False) -> Run:
    """Simulates a plan in closed loop: wheel motors under PID, UWB fused with odometry, tracking, faults.

    plan_or_scenario: a Plan, or what plan() takes (then planned first).
    seed: seeds every random generator (default: the scenario's sim.seed).
    progress: called with the fraction of the run done, in [0, 1].
    threads: threads that step the robots from 64 robots on (0: every core); the results do not depend on it.

    Raises ScenarioError for a run the scenario cannot make. Releases the GIL while it runs."""
    seed = None if seed is None else _integer(seed, "seed", 0, 2**64 - 1)
    threads = _integer(threads, "threads")
    allow_infeasible = _flag(allow_infeasible, "allow_infeasible")
    if not isinstance(plan_or_scenario, Plan):
        plan_or_scenario = plan(plan_or_scenario, allow_infeasible=allow_infeasible)
    return _core.simulate(plan_or_scenario, seed, progress, threads)


def _log(value: Any) -> Any:
    # A path is read by the library's CSV readers; anything else is taken as an array.
    if isinstance(value, (str, os.PathLike)):
        return os.fspath(value)
    return value


def localize(scenario: ScenarioLike = None, *, ranges: Any = None, odometry: Any = None, truth: Any = None,
             recording: Union[str, "os.PathLike[str]", None] = None, robot: Optional[str] = None,
             out_dir: Union[str, "os.PathLike[str]", None] = None, report: bool = True) -> dict:
    """Replays recorded ranges (and odometry) through the robots' localization, as ``formation localize``.

    scenario: what plan() takes; its uwb, ekf and robot.wheel_base keys, leader.start the first guess.
    ranges: RANGES.csv's path, or an (N, 3) or (N, 4) array of rows t s, anchor, range m[, tag].
    odometry: ODOM.csv's path, or an (M, 3) array of t s, v_left, v_right m/s; None: no odometry.
    truth: TRUTH.csv's path, or a (K, 3) or (K, 4) array of t s, x m, y m[, heading rad].
    recording: instead of ranges and odometry, a ``run --record`` / ``launch --record`` file: the measured
    ranges and wheel speeds of robot (None: the first), starting where the scenario's plan starts it.
    out_dir: also write estimate.csv, summary.json and (with report) report.html there.

    Returns {"summary": summary.json as a dict, "estimate": estimate.csv's columns as arrays}. Raises
    ScenarioError for the scenario, ValueError (``file:line: column: what``, or ``file: offset N: what``
    for a recording) for a log, and TypeError for both or neither of ranges and recording. Releases the
    GIL while it replays."""
    if (ranges is None) == (recording is None):
        raise TypeError("localize() takes ranges or recording, one of the two")
    if recording is not None and odometry is not None:
        raise TypeError("localize() takes odometry with ranges, not with a recording (it holds the wheel speeds)")
    if robot is not None and recording is None:
        raise TypeError("localize() takes robot with a recording only")
    text = file = None
    if isinstance(scenario, Mapping):
        text = json.dumps(scenario, allow_nan=True, default=_json_value)
    elif scenario is not None:
        file = os.fspath(scenario)
    return _core.localize(text, file, None if ranges is None else _log(ranges),
                          None if odometry is None else _log(odometry), None if truth is None else _log(truth),
                          None if recording is None else os.fspath(recording), "" if robot is None else str(robot),
                          None if out_dir is None else os.fspath(out_dir), _flag(report, "report"))


def cubic_path(start: Sequence[float], goal: Sequence[float]) -> Path:
    """The paper's cubic y(x) (eq 1-2) from start to goal poses (x m, y m, heading rad)."""
    return _core.cubic_path(list(start), list(goal))


def route(kind: str, start: Sequence[float], goal: Sequence[float],
          via: Sequence[Sequence[float]] = ()) -> Path:
    """A parametric path ("hermite" or "quintic") through start, the waypoints via ((x, y) or
    (x, y, heading)) and goal; poses as (x m, y m, heading rad)."""
    return _core.route(kind, list(start), list(goal), [list(point) for point in via])


def velocity_profile(length: float, max_speed: float, max_accel: float) -> VelocityProfile:
    """The trapezoidal profile (eq 3-10) over a path of `length` m, or triangular when too short to cruise."""
    return _core.velocity_profile(_real(length, "length"), _real(max_speed, "max_speed"),
                                  _real(max_accel, "max_accel"))


def formation_offsets(shape: str = _FORMATION["shape"], *, side: float = _FORMATION["side"],
                      spacing: float = _FORMATION["spacing"], count: int = _FORMATION["count"],
                      columns: int = _FORMATION["columns"], followers: Sequence[Mapping[str, Any]] = ()) -> list:
    """Each follower's offset (x ahead, y left, m) in its parent's frame for a formation shape, as
    dicts {name, parent, x, y}; `followers` ({name, x, y, parent}) for the custom shape."""
    return _core.formation_offsets(shape, _real(side, "side"), _real(spacing, "spacing"), _integer(count, "count"),
                                   _integer(columns, "columns"), [dict(item) for item in followers])


def uwb_fix(anchors: Any, ranges: Any, *, tag_height: float = _UWB["tag_height"],
            range_noise_std: float = _UWB["range_noise_std"], reject_outliers: bool = True) -> dict:
    """The maximum-likelihood 2-D position from one ranging round (ranges of shape (N,)) or many ((M, N));
    NaN marks a missing range. anchors: (N, 3) positions, m. Returns x, y (m), covariance (m², 2x2 per
    round), status, ranges_used, rejected."""
    return _core.uwb_fix(anchors, ranges, _real(tag_height, "tag_height"), _real(range_noise_std, "range_noise_std"),
                         _flag(reject_outliers, "reject_outliers"))


def position_crb(anchors: Any, xy: Any, *, tag_height: float = _UWB["tag_height"],
                 range_noise_std: float = _UWB["range_noise_std"]) -> Any:
    """The Cramér–Rao bound (m², 2x2) of the position at xy ((2,) or (M, 2), m), one range per anchor."""
    return _core.position_crb(anchors, xy, _real(tag_height, "tag_height"), _real(range_noise_std, "range_noise_std"))


def kanayama(reference: Mapping[str, Any], x: Any, y: Any, heading: Any, *, k_x: float = _CONTROL["k_x"],
             k_y: float = _CONTROL["k_y"], k_theta: float = _CONTROL["k_theta"]) -> dict:
    """Kanayama's tracking law: v = v_r cos e_θ + k_x e_x, ω = ω_r + v_r (k_y e_y + k_θ sin e_θ), for a
    reference (x, y, heading, v, omega: as Plan.reference returns) and the estimated poses x, y, heading."""
    return _core.kanayama(dict(reference), x, y, heading, _real(k_x, "k_x"), _real(k_y, "k_y"),
                          _real(k_theta, "k_theta"))


def pure_pursuit_curvature(x: Any, y: Any) -> Any:
    """The curvature 2·y/(x² + y²) (1/m, positive to the left) of the arc from the robot through look-ahead
    points (x, y) given in the robot's frame (x ahead, y to the left), for floats or arrays."""
    return _core.pure_pursuit_curvature(x, y)


def pursuit(path: Any, x: float, y: float, heading: float, *, law: str = "regulated_pure_pursuit", now: int = 0,
            reference_speed: float = 0.0, speed: float = 0.0, ends_at_goal: bool = False,
            reference_ended: bool = False, params: Optional[Mapping[str, Any]] = None) -> dict:
    """One step of a pursuit law (control.law pure_pursuit or regulated_pure_pursuit) as the robots run it:
    the robot at (x, y, heading) on the reference path `path` ((N, 2), in time order, its point now at
    index `now`), at the schedule's `reference_speed` and its own `speed`. `params`: control.pursuit keys
    over their defaults. Returns v, omega, lookahead (x, y), along_error (m behind schedule), rotating."""
    if not isinstance(law, str):
        raise TypeError(f"law: expected a str, not {type(law).__name__}")
    return _core.pursuit(law, path, _real(x, "x"), _real(y, "y"), _real(heading, "heading"), _integer(now, "now"),
                         _real(reference_speed, "reference_speed"), _real(speed, "speed"),
                         _flag(ends_at_goal, "ends_at_goal"), _flag(reference_ended, "reference_ended"),
                         dict(params or {}))


def safety_filter(x: Any, y: Any, heading: Any, v: Any, omega: Any, *, position_std: Any = None,
                  radius: float = _ROBOT["radius"], wheel_base: float = _ROBOT["wheel_base"],
                  max_wheel_speed: float = _ROBOT["max_wheel_speed"],
                  params: Optional[Mapping[str, Any]] = None) -> dict:
    """The robots' safety filters at one instant, as every robot runs it (docs/design.md, "Safety at run
    time"): robot i's nominal command (v[i], omega[i]) changed as little as possible so that it keeps clear
    of every other robot of the arrays within safety.sensing_radius (the nearest 32), each at its pose
    (x, y, heading), its own nominal command and its position's σ (position_std, m; None: 0). `params`:
    safety keys over their defaults. Returns v, omega (arrays), status (per robot: "none", "adjusted",
    "blocked") and neighbors (how many each filtered against)."""
    return _core.safety_filter(x, y, heading, v, omega, position_std, _real(radius, "radius"),
                               _real(wheel_base, "wheel_base"), _real(max_wheel_speed, "max_wheel_speed"),
                               dict(params or {}))
