"""Per-episode statistics of N runs, streamed step by step from a batch ``info`` (pure numpy).

The names and definitions agree with :mod:`scenarios.metrics` (which works on stored time series);
here they are streamed, so a benchmark episode stores nothing per step. Each chair is started on
its own (:meth:`EpisodeStats.start` with its index), updated with the batch's ``info`` and an
``active`` mask, and read per chair (:meth:`EpisodeStats.metrics`). Signs: SPEC §2 (distance
+ forward along the path, heading + turning left).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from wheelchair_core.errors import check_int, check_range

EPISODE_METRICS: tuple[str, ...] = (
    "distance_m", "rollback_m", "rider_work_j", "motor_work_j", "max_speed_m_s",
    "heading_drift_rad", "tipped", "simulated_s",
)
"""Metric names of :meth:`EpisodeStats.metrics`, in report order."""

_TWO_PI = 2.0 * np.pi


def _column(info: Mapping[str, Any], key: str, n: int, width: int = 0) -> np.ndarray:
    """``info[key]`` as an (n,) float array, or (n, width); a one-chair info's scalars and
    (k,) arrays are taken as a batch of one."""
    value = np.asarray(info[key], dtype=np.float64)
    return value.reshape((n, width) if width else (n,))


def _errors(info: Mapping[str, Any], n: int) -> np.ndarray:
    """(n,) True where the step ended on a MuJoCo warning (``physics_error`` not empty)."""
    error = info.get("physics_error")
    if error is None:
        return np.zeros(n, dtype=bool)
    return np.asarray(error, dtype=object).reshape(n) != ""


class EpisodeStats:
    """Streams the metrics of the episodes of N chairs; every attribute is an (N,) array.

    Metrics (``metrics(i)``):
        distance_m: distance along the path from the start pose, m (− = rolled back).
        rollback_m: largest retreat from the furthest point reached so far, m (≥ 0).
        rider_work_j: positive work of the rider's hand-rim torque, J.
        motor_work_j: positive mechanical work of both hub motors, Σ max(0, τ·ω_rel)·dt, J.
        max_speed_m_s: largest |forward speed|, m/s.
        heading_drift_rad: heading now minus at the start, rad, + left, wrapped to ±π.
        tipped: the chair fell, bool: tipped backwards past θtip, or a part that only a fall
            puts on the ground (backrest, footrest, the rider's head) touched it, as forwards.
        simulated_s: simulated time since the chair's start, s.

    Args:
        dt: control period, s (> 0).
        n: number of chairs, ≥ 1.
    """

    def __init__(self, dt: float, n: int = 1) -> None:
        check_range("dt", dt, 0.0, 1.0, "s", low_inclusive=False)
        self.n = check_int("n", n, 1, 1 << 30)
        self.dt = float(dt)
        z = np.zeros(n)
        self.distance0_m, self.heading0_rad, self.distance_m = z.copy(), z.copy(), z.copy()
        self.furthest_m, self.rollback_m, self.rider_work_j = z.copy(), z.copy(), z.copy()
        self.motor_work_j, self.max_speed_m_s = z.copy(), z.copy()
        self.heading_drift_rad = z
        self.tipped = np.zeros(n, dtype=bool)
        self.steps = np.zeros(n, dtype=np.int64)

    def start(self, info: Mapping[str, Any] | None,
              chairs: Sequence[int] | np.ndarray | None = None) -> None:
        """Begin the episodes of ``chairs`` (None: all) at the state described by a reset
        ``info`` of the batch (None: all zero); the other chairs go on."""
        idx = slice(None) if chairs is None else np.asarray(chairs, dtype=np.intp)
        if info is None:
            self.distance0_m[idx] = 0.0
            self.heading0_rad[idx] = 0.0
        else:
            self.distance0_m[idx] = _column(info, "distance_m", self.n)[idx]
            self.heading0_rad[idx] = _column(info, "heading_rad", self.n)[idx]
        for a in (self.distance_m, self.furthest_m, self.rollback_m, self.rider_work_j,
                  self.motor_work_j, self.max_speed_m_s, self.heading_drift_rad):
            a[idx] = 0.0
        self.tipped[idx] = False
        self.steps[idx] = 0

    def update(self, info: Mapping[str, Any], active: np.ndarray | None = None) -> np.ndarray:
        """Add one step of the ``active`` chairs (None: all) from the batch's ``info``;
        returns the (N,) distance each travelled in it, m (+ forward; 0 where not active).

        A step that ended on a MuJoCo warning (``info["physics_error"]``) counts as a step and
        adds nothing else: its ``info`` describes the pose MuJoCo reset the simulation to, not
        the failed state, so the metrics stay those of the last valid step.
        """
        n = self.n
        on = np.ones(n, dtype=bool) if active is None else np.asarray(active, dtype=bool)
        self.steps += on
        valid = on & ~_errors(info, n)
        d = _column(info, "distance_m", n) - self.distance0_m
        delta = np.where(valid, d - self.distance_m, 0.0)
        self.distance_m = np.where(valid, d, self.distance_m)
        self.furthest_m = np.where(valid, np.maximum(self.furthest_m, d), self.furthest_m)
        self.rollback_m = np.where(valid, np.maximum(self.rollback_m, self.furthest_m - d),
                                   self.rollback_m)
        dt = self.dt
        power = _column(info, "rider_power_w", n)
        self.rider_work_j = np.where(valid, self.rider_work_j + power * dt, self.rider_work_j)
        motor = _column(info, "motor_torque_nm", n, 2)
        rel = _column(info, "wheel_speed_rad_s", n, 2) + _column(
            info, "pitch_rate_rad_s", n)[:, None]  # relative to the frame
        work = np.maximum(motor * rel, 0.0)
        self.motor_work_j = np.where(valid, self.motor_work_j + (work[:, 0] + work[:, 1]) * dt,
                                     self.motor_work_j)
        speed = np.abs(_column(info, "forward_speed_m_s", n))
        self.max_speed_m_s = np.where(valid, np.maximum(self.max_speed_m_s, speed),
                                      self.max_speed_m_s)
        drift = _column(info, "heading_rad", n) - self.heading0_rad
        drift = drift - _TWO_PI * np.round(drift / _TWO_PI)  # wrapped to ±π
        self.heading_drift_rad = np.where(valid, drift, self.heading_drift_rad)
        tipped = np.asarray(info["tipped"], dtype=bool).reshape(n)
        self.tipped = self.tipped | (valid & tipped)
        return delta

    def metrics(self, i: int = 0) -> dict[str, float | bool]:
        """Chair ``i``'s metrics so far, Python numbers (see the class docstring)."""
        return {
            "distance_m": float(self.distance_m[i]),
            "rollback_m": float(self.rollback_m[i]),
            "rider_work_j": float(self.rider_work_j[i]),
            "motor_work_j": float(self.motor_work_j[i]),
            "max_speed_m_s": float(self.max_speed_m_s[i]),
            "heading_drift_rad": float(self.heading_drift_rad[i]),
            "tipped": bool(self.tipped[i]),
            "simulated_s": float(self.steps[i] * self.dt),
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

    def __call__(self, stats: EpisodeStats) -> np.ndarray:
        """(N,) whether each chair's episode so far meets every criterion."""
        ok = ~stats.tipped
        if self.min_distance_m is not None:
            ok = ok & (stats.distance_m >= self.min_distance_m)
        if self.max_abs_distance_m is not None:
            ok = ok & (np.abs(stats.distance_m) <= self.max_abs_distance_m)
        if self.max_speed_m_s is not None:
            ok = ok & (stats.max_speed_m_s <= self.max_speed_m_s)
        if self.max_abs_heading_drift_rad is not None:
            ok = ok & (np.abs(stats.heading_drift_rad) <= self.max_abs_heading_drift_rad)
        if self.max_rollback_m is not None:
            ok = ok & (stats.rollback_m <= self.max_rollback_m)
        return ok
