"""Type stubs of the formation module. SI units: m, s, rad, m/s, rad/s; REP 103 frames."""

import os
from typing import Any, Callable, Mapping, Optional, Sequence, TypedDict, Union, overload

import numpy as np
import numpy.typing as npt

__version__: str

FloatArray = npt.NDArray[np.float64]
ScenarioLike = Union[Mapping[str, Any], str, os.PathLike[str], None]
Progress = Optional[Callable[[float], Any]]

class ScenarioError(ValueError):
    """A scenario key or value is refused; the message names the dotted key."""
    key: str

class InfeasiblePlanError(ValueError):
    """The plan breaks a wheel limit or the minimum separation."""
    violations: list[str]

class Reference(TypedDict):
    x: FloatArray          # m
    y: FloatArray          # m
    heading: FloatArray    # rad, (-pi, pi]
    v: FloatArray          # m/s
    omega: FloatArray      # rad/s
    curvature: FloatArray  # 1/m, positive turning left
    v_left: FloatArray     # m/s
    v_right: FloatArray    # m/s
    accel: FloatArray      # m/s^2

class ScalarReference(TypedDict):
    x: float
    y: float
    heading: float
    v: float
    omega: float
    curvature: float
    v_left: float
    v_right: float
    accel: float

class Plan:
    @property
    def info(self) -> dict[str, Any]:
        """What plan.json holds."""
    @property
    def robots(self) -> list[str]:
        """The robots' names, the leader first."""
    @property
    def duration(self) -> float:
        """s, the leader's motion."""
    @property
    def times(self) -> FloatArray:
        """s, the plan's samples: every sim.dt from 0, the last at the duration."""
    @overload
    def reference(self, robot: Union[str, int], t: float) -> ScalarReference: ...
    @overload
    def reference(self, robot: Union[str, int], t: npt.ArrayLike) -> Reference:
        """The exact reference of a robot (name or index) at times t (s; after the end: at rest at the goal)."""
    @overload
    def clearance(self, robot: Union[str, int], t: float) -> float: ...
    @overload
    def clearance(self, robot: Union[str, int], t: npt.ArrayLike) -> FloatArray:
        """m that a robot's footprint keeps from the nearest obstacle or arena wall at times t (s): the signed
        distance from its reference's centre minus robot.radius, negative inside; +inf without obstacles."""
    def table(self) -> dict[str, npt.NDArray[Any]]:
        """plan.csv's columns (t, robot, x, y, heading, v, omega, curvature, v_left, v_right, accel,
        v_paper, omega_paper, v_left_paper, v_right_paper), robot as str, the others float64."""
    def write(self, out_dir: Union[str, os.PathLike[str]], report: bool = True) -> list[str]:
        """Writes the files of `formation plan` into out_dir; returns their paths."""

class Run:
    @property
    def plan(self) -> Plan: ...
    @property
    def summary(self) -> dict[str, Any]:
        """What summary.json holds."""
    @property
    def seed(self) -> int: ...
    def table(self) -> dict[str, npt.NDArray[Any]]:
        """robots.csv's columns (t, robot, x_ref, y_ref, heading_ref, v_ref, omega_ref, x, y, heading, v,
        omega, v_left, v_right, x_est, y_est, heading_est, v_cmd, omega_cmd, status)."""
    def write(self, out_dir: Union[str, os.PathLike[str]], report: bool = True) -> list[str]:
        """Writes the files of `formation run` into out_dir; returns their paths."""

class PathPoints(TypedDict):
    u: FloatArray               # the path parameter
    x: FloatArray               # m
    y: FloatArray               # m
    dx: FloatArray              # dp/du, m per unit of u
    dy: FloatArray
    heading: FloatArray         # rad
    curvature: FloatArray       # 1/m
    curvature_rate: FloatArray  # dkappa/ds, 1/m^2

class Path:
    @property
    def kind(self) -> str: ...
    @property
    def length(self) -> float:
        """m, S_max of eq (4)."""
    @property
    def parameter_end(self) -> float: ...
    @property
    def cubic_coefficients(self) -> Optional[tuple[float, float, float, float]]:
        """[a0, a1, a2, a3] of eq (1) for a cubic path."""
    def evaluate(self, u: npt.ArrayLike) -> PathPoints: ...
    def at_arc_length(self, s: npt.ArrayLike) -> PathPoints: ...
    def arc_length(self, u: npt.ArrayLike) -> FloatArray: ...
    def parameter_at(self, s: npt.ArrayLike) -> FloatArray: ...

class ProfileSamples(TypedDict):
    s: FloatArray  # m
    v: FloatArray  # m/s
    a: FloatArray  # m/s^2

class VelocityProfile:
    @property
    def kind(self) -> str: ...
    @property
    def length(self) -> float: ...
    @property
    def duration(self) -> float: ...
    @property
    def accel_time(self) -> float: ...
    @property
    def cruise_end(self) -> float: ...
    @property
    def peak_speed(self) -> float: ...
    def at(self, t: npt.ArrayLike) -> ProfileSamples:
        """S(t), V(t) and the acceleration (eq 10)."""
    def time_at(self, s: npt.ArrayLike) -> FloatArray:
        """T(S) (eq 9)."""

def default_scenario() -> dict[str, Any]: ...
def load_scenario(path: Union[str, os.PathLike[str]]) -> dict[str, Any]: ...
def plan(scenario: ScenarioLike = None, *, allow_infeasible: bool = False, max_samples: float = ...,
         progress: Progress = None) -> Plan: ...
def simulate(plan_or_scenario: Union[Plan, ScenarioLike] = None, *, seed: Optional[int] = None,
             progress: Progress = None, threads: int = 0, allow_infeasible: bool = False) -> Run: ...
class Localization(TypedDict):
    summary: dict[str, Any]         # summary.json of formation localize
    estimate: dict[str, FloatArray]  # estimate.csv's columns: t, x, y, heading, xx, xy, yy

def localize(scenario: ScenarioLike = None, *, ranges: Union[str, os.PathLike[str], npt.ArrayLike, None] = None,
             odometry: Union[str, os.PathLike[str], npt.ArrayLike, None] = None,
             truth: Union[str, os.PathLike[str], npt.ArrayLike, None] = None,
             recording: Union[str, os.PathLike[str], None] = None, robot: Optional[str] = None,
             out_dir: Union[str, os.PathLike[str], None] = None, report: bool = True) -> Localization: ...
def cubic_path(start: Sequence[float], goal: Sequence[float]) -> Path: ...
def route(kind: str, start: Sequence[float], goal: Sequence[float], via: Sequence[Sequence[float]] = ()) -> Path: ...
def velocity_profile(length: float, max_speed: float, max_accel: float) -> VelocityProfile: ...
def formation_offsets(shape: str = "triangle", *, side: float = 10.0, spacing: float = 5.0, count: int = 2,
                      columns: int = 3, followers: Sequence[Mapping[str, Any]] = ()) -> list[dict[str, Any]]: ...
def uwb_fix(anchors: npt.ArrayLike, ranges: npt.ArrayLike, *, tag_height: float = 0.3,
            range_noise_std: float = 0.1, reject_outliers: bool = True) -> dict[str, Any]: ...
def position_crb(anchors: npt.ArrayLike, xy: npt.ArrayLike, *, tag_height: float = 0.3,
                 range_noise_std: float = 0.1) -> FloatArray: ...
def kanayama(reference: Mapping[str, npt.ArrayLike], x: npt.ArrayLike, y: npt.ArrayLike, heading: npt.ArrayLike, *,
             k_x: float = 2.0, k_y: float = 0.5, k_theta: float = 1.5) -> dict[str, FloatArray]: ...
def pure_pursuit_curvature(x: npt.ArrayLike, y: npt.ArrayLike) -> FloatArray: ...
def safety_filter(x: npt.ArrayLike, y: npt.ArrayLike, heading: npt.ArrayLike, v: npt.ArrayLike,
                  omega: npt.ArrayLike, *, position_std: Optional[npt.ArrayLike] = None, radius: float = 0.3, wheel_base: float = 0.5,
                  max_wheel_speed: float = 2.5, params: Optional[Mapping[str, Any]] = None) -> dict[str, Any]: ...
def pursuit(path: npt.ArrayLike, x: float, y: float, heading: float, *, law: str = "regulated_pure_pursuit",
            now: int = 0, reference_speed: float = 0.0, speed: float = 0.0, ends_at_goal: bool = False,
            reference_ended: bool = False, params: Optional[Mapping[str, Any]] = None) -> dict[str, Any]: ...
