"""Per-episode statistics of a run, accumulated step by step from the env's ``info`` (pure).

The names and definitions agree with :mod:`scenarios.metrics` (which works on stored time series);
here they are streamed, so a benchmark episode stores nothing per step. Signs: SPEC §2 (distance
+ forward along the path, heading + turning left).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from wheelchair_env.errors import check_range

EPISODE_METRICS: tuple[str, ...] = (
    "distance_m", "rollback_m", "rider_work_j", "motor_work_j", "max_speed_m_s",
    "heading_drift_rad", "tipped", "simulated_s",
)
"""Metric names of :meth:`EpisodeStats.metrics`, in report order."""


class EpisodeStats:
    """Streams the metrics of one episode.

    Metrics (``metrics()``):
        distance_m: distance along the path from the start pose, m (− = rolled back).
        rollback_m: largest retreat from the furthest point reached so far, m (≥ 0).
        rider_work_j: positive work of the rider's hand-rim torque, J.
        motor_work_j: positive mechanical work of both hub motors, Σ max(0, τ·ω_rel)·dt, J.
        max_speed_m_s: largest |forward speed|, m/s.
        heading_drift_rad: heading now minus at the start, rad, + left, wrapped to ±π.
        tipped: the chair fell, bool: tipped backwards past θtip, or a part that only a fall
            puts on the ground (backrest, footrest, the rider's head) touched it, as forwards.
        simulated_s: simulated time since reset, s.

    Args:
        dt: control period, s (> 0).
    """

    def __init__(self, dt: float) -> None:
        check_range("dt", dt, 0.0, 1.0, "s", low_inclusive=False)
        self.dt = float(dt)
        self.start(None)

    def start(self, info: Mapping[str, Any] | None) -> None:
        """Begin an episode at the state described by the reset ``info`` (None: all zero)."""
        self.distance0_m = float(info["distance_m"]) if info is not None else 0.0
        self.heading0_rad = float(info["heading_rad"]) if info is not None else 0.0
        self.distance_m = 0.0
        self.furthest_m = 0.0
        self.rollback_m = 0.0
        self.rider_work_j = 0.0
        self.motor_work_j = 0.0
        self.max_speed_m_s = 0.0
        self.heading_drift_rad = 0.0
        self.tipped = False
        self.steps = 0

    def update(self, info: Mapping[str, Any]) -> float:
        """Add one step; returns the distance travelled in it, m (+ forward).

        A step that ended on a MuJoCo warning (``info["physics_error"]``) counts as a step and
        adds nothing else: its ``info`` describes the pose MuJoCo reset the simulation to, not
        the failed state, so the metrics stay those of the last valid step.
        """
        if "physics_error" in info:
            self.steps += 1
            return 0.0
        d = float(info["distance_m"]) - self.distance0_m
        delta = d - self.distance_m
        self.distance_m = d
        if d > self.furthest_m:
            self.furthest_m = d
        retreat = self.furthest_m - d
        if retreat > self.rollback_m:
            self.rollback_m = retreat
        dt = self.dt
        self.rider_work_j += float(info["rider_power_w"]) * dt
        motor = info["motor_torque_nm"]
        rel = info["wheel_speed_rad_s"] + info["pitch_rate_rad_s"]  # relative to the frame
        self.motor_work_j += (max(0.0, motor[0] * rel[0]) + max(0.0, motor[1] * rel[1])) * dt
        speed = abs(float(info["forward_speed_m_s"]))
        if speed > self.max_speed_m_s:
            self.max_speed_m_s = speed
        self.heading_drift_rad = math.remainder(float(info["heading_rad"]) - self.heading0_rad,
                                                2.0 * math.pi)
        self.tipped = self.tipped or bool(info["tipped"])
        self.steps += 1
        return delta

    def metrics(self) -> dict[str, float | bool]:
        """The episode's metrics so far (see the class docstring)."""
        return {
            "distance_m": self.distance_m,
            "rollback_m": self.rollback_m,
            "rider_work_j": self.rider_work_j,
            "motor_work_j": self.motor_work_j,
            "max_speed_m_s": self.max_speed_m_s,
            "heading_drift_rad": self.heading_drift_rad,
            "tipped": self.tipped,
            "simulated_s": self.steps * self.dt,
        }


@dataclass(frozen=True)
class SuccessCriteria:
    """When an episode of a task counts as a success; every criterion given must hold.

    All are checked on the :class:`EpisodeStats` at the last step; not tipping is always
    required. ``None`` disables a criterion.

    Attributes:
        min_distance_m: distance along the path at least this, m.
        max_abs_distance_m: |distance| at most this, m (holding still).
        max_speed_m_s: the largest |forward speed| at most this, m/s.
        max_abs_heading_drift_rad: |heading drift| at most this, rad.
        max_rollback_m: roll-back at most this, m.
    """

    min_distance_m: float | None = None
    max_abs_distance_m: float | None = None
    max_speed_m_s: float | None = None
    max_abs_heading_drift_rad: float | None = None
    max_rollback_m: float | None = None

    def __post_init__(self) -> None:
        for name in ("min_distance_m", "max_abs_distance_m", "max_speed_m_s",
                     "max_abs_heading_drift_rad", "max_rollback_m"):
            value = getattr(self, name)
            if value is not None:
                check_range(f"success.{name}", value, -1e3 if name == "min_distance_m" else 0.0,
                            1e3)

    def __call__(self, stats: EpisodeStats) -> bool:
        """Whether the episode so far meets every criterion."""
        return not stats.tipped and all((
            self.min_distance_m is None or stats.distance_m >= self.min_distance_m,
            self.max_abs_distance_m is None or abs(stats.distance_m) <= self.max_abs_distance_m,
            self.max_speed_m_s is None or stats.max_speed_m_s <= self.max_speed_m_s,
            self.max_abs_heading_drift_rad is None
            or abs(stats.heading_drift_rad) <= self.max_abs_heading_drift_rad,
            self.max_rollback_m is None or stats.rollback_m <= self.max_rollback_m,
        ))
