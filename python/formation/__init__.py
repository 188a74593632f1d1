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
import os
from typing import Any, Callable, Mapping, Optional, Sequence, Union

from . import _core
from ._core import InfeasiblePlanError, Path, Plan, Run, ScenarioError, VelocityProfile

__all__ = [
    "InfeasiblePlanError", "Path", "Plan", "Run", "ScenarioError", "VelocityProfile",
    "cubic_path", "default_scenario", "formation_offsets", "kanayama", "load_scenario", "plan",
    "position_crb", "route", "simulate", "uwb_fix", "velocity_profile",
]

__version__ = "0.1.0"

ScenarioLike = Union[Mapping[str, Any], str, "os.PathLike[str]", None]
Progress = Optional[Callable[[float], Any]]

# The building blocks' defaults are the core's (the parameter structs' member initialisers), read once here.
_DEFAULTS = _core.default_scenario()
_FORMATION = _DEFAULTS["formation"]
_UWB = _DEFAULTS["uwb"]
_CONTROL = _DEFAULTS["control"]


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
    if scenario is None:
        return _core.plan_default(bool(allow_infeasible), float(max_samples), progress)
    if isinstance(scenario, Mapping):
        text = json.dumps(scenario, allow_nan=True, default=_json_value)
        return _core.plan_from_text(text, bool(allow_infeasible), float(max_samples), progress)
    return _core.plan_from_file(os.fspath(scenario), bool(allow_infeasible), float(max_samples), progress)


def simulate(plan_or_scenario: Union[Plan, ScenarioLike] = None, *, seed: Optional[int] = None,
             progress: Progress = None, threads: int = 0, allow_infeasible: bool = False) -> Run:
    """Simulates a plan in closed loop: wheel motors under PID, UWB fused with odometry, tracking, faults.

    plan_or_scenario: a Plan, or what plan() takes (then planned first).
    seed: seeds every random generator (default: the scenario's sim.seed).
    progress: called with the fraction of the run done, in [0, 1].
    threads: threads that step the robots from 64 robots on (0: every core); the results do not depend on it.

    Raises ScenarioError for a run the scenario cannot make. Releases the GIL while it runs."""
    if not isinstance(plan_or_scenario, Plan):
        plan_or_scenario = plan(plan_or_scenario, allow_infeasible=allow_infeasible)
    if seed is not None and not (0 <= int(seed) < 2**64):
        raise ValueError(f"seed: {seed} is not in [0, 2**64)")
    return _core.simulate(plan_or_scenario, None if seed is None else int(seed), progress, int(threads))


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
    return _core.velocity_profile(float(length), float(max_speed), float(max_accel))


def formation_offsets(shape: str = _FORMATION["shape"], *, side: float = _FORMATION["side"],
                      spacing: float = _FORMATION["spacing"], count: int = _FORMATION["count"],
                      columns: int = _FORMATION["columns"], followers: Sequence[Mapping[str, Any]] = ()) -> list:
    """Each follower's offset (x ahead, y left, m) in its parent's frame for a formation shape, as
    dicts {name, parent, x, y}; `followers` ({name, x, y, parent}) for the custom shape."""
    return _core.formation_offsets(shape, float(side), float(spacing), int(count), int(columns),
                                   [dict(item) for item in followers])


def uwb_fix(anchors: Any, ranges: Any, *, tag_height: float = _UWB["tag_height"],
            range_noise_std: float = _UWB["range_noise_std"], reject_outliers: bool = True) -> dict:
    """The maximum-likelihood 2-D position from one ranging round (ranges of shape (N,)) or many ((M, N));
    NaN marks a missing range. anchors: (N, 3) positions, m. Returns x, y (m), covariance (m², 2x2 per
    round), status, ranges_used, rejected."""
    return _core.uwb_fix(anchors, ranges, float(tag_height), float(range_noise_std), bool(reject_outliers))


def position_crb(anchors: Any, xy: Any, *, tag_height: float = _UWB["tag_height"],
                 range_noise_std: float = _UWB["range_noise_std"]) -> Any:
    """The Cramér–Rao bound (m², 2x2) of the position at xy ((2,) or (M, 2), m), one range per anchor."""
    return _core.position_crb(anchors, xy, float(tag_height), float(range_noise_std))


def kanayama(reference: Mapping[str, Any], x: Any, y: Any, heading: Any, *, k_x: float = _CONTROL["k_x"],
             k_y: float = _CONTROL["k_y"], k_theta: float = _CONTROL["k_theta"]) -> dict:
    """Kanayama's tracking law: v = v_r cos e_θ + k_x e_x, ω = ω_r + v_r (k_y e_y + k_θ sin e_θ), for a
    reference (x, y, heading, v, omega: as Plan.reference returns) and the estimated poses x, y, heading."""
    return _core.kanayama(dict(reference), x, y, heading, float(k_x), float(k_y), float(k_theta))
