"""The controller interface and its logging record.

A controller sees only the observation, the control period and the chair summary
(:class:`wheelchair_env.chair_summary.ChairSummary`); it never imports MuJoCo.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

_NAN = math.nan
_ZERO2 = (0.0, 0.0)


@dataclass(frozen=True)
class ControllerRecord:
    """Snapshot of a controller's internals after its last ``act()``, for logging.

    Estimates are NaN when the controller has no observer. Torques are (left, right), N·m,
    + forward.

    Attributes:
        theta_p: θ̂p, rad, + nose-up.
        omega_p: ω̂p, rad/s, + nose-up.
        omega_f: ω̂f, rad/s, + forward.
        d_p: d̂p, N·m.
        d_f: d̂f, N·m (both wheels).
        d_wheels: (d̂L, d̂R), N·m.
        phi: φ̂ = θ̂p − θtip, rad.
        alpha: assistance ratio of the ratio law (eq. 9 or constant), dimensionless, before the
            speed limit.
        speed_m_s: the unit's own forward speed estimate used by the speed limit, m/s,
            + forward (NaN without a limit).
        speed_factor: the assisted-speed limit's factor g(v) ∈ [0, 1] (1 without a limit).
        region: phase-plane region of (φ̂, ω̂p), "A"/"B"/"C", or "" without observer.
        torque_assist: eq. 8 assistance as delivered (clipped to ± peak motor torque; the
            assistance has priority over the compensators, :mod:`controllers.composed`), so
            torque_assist + torque_gravity + torque_lateral = torque_total per wheel.
        torque_assist_commanded: eq. 8 assistance as the law asks (before the clip).
        gate: (left, right) factor on each wheel's compensation, in [0, 1]: the safety factor
            α/α_max where that wheel's compensation is forward, times the speed limit's g(v)
            where it drives along the motion, times the share the motors deliver when they
            saturate; else 1 (:mod:`controllers.composed`).
        torque_gravity: gravity compensation (SPEC §5), as applied (after the gate).
        torque_lateral: lateral compensation (SPEC §6), as applied (after the gate).
        torque_total: the motor torque commanded (after clipping to the motor limit).
        saturated: whether the clip to ±peak_motor_torque_nm was active.
        missing: (gyro, encoder, accelerometer, push) missing at this step (NaN/inf).
    """

    theta_p: float = _NAN
    omega_p: float = _NAN
    omega_f: float = _NAN
    d_p: float = _NAN
    d_f: float = _NAN
    d_wheels: tuple[float, float] = (_NAN, _NAN)
    phi: float = _NAN
    alpha: float = _NAN
    speed_m_s: float = _NAN
    speed_factor: float = 1.0
    region: str = ""
    gate: tuple[float, float] = (1.0, 1.0)
    torque_assist: tuple[float, float] = _ZERO2
    torque_assist_commanded: tuple[float, float] = _ZERO2
    torque_gravity: tuple[float, float] = _ZERO2
    torque_lateral: tuple[float, float] = _ZERO2
    torque_total: tuple[float, float] = _ZERO2
    saturated: bool = False
    missing: tuple[bool, bool, bool, bool] = (False, False, False, False)


class Controller(ABC):
    """Maps measurements to hub-motor torques.

    Call :meth:`reset` before the first :meth:`act` of every episode.
    """

    @abstractmethod
    def reset(self, chair, dt: float) -> None:
        """Prepare for an episode.

        Args:
            chair: the chair summary (every physical number comes from here).
            dt: control period, s.
        """

    @abstractmethod
    def act(self, observation: Mapping[str, np.ndarray]) -> np.ndarray:
        """Motor torques (left, right), N·m, + forward, shape (2,)."""

    def torques(self, observation: Mapping[str, np.ndarray]) -> tuple[float, float]:
        """:meth:`act` as two Python floats (left, right), N·m; controllers may override it
        with a cheaper path (:func:`~controllers.policy.as_policy` calls this one)."""
        left, right = self.act(observation).tolist()
        return left, right

    @property
    @abstractmethod
    def record(self) -> ControllerRecord:
        """Read-only snapshot of the internals after the last :meth:`act`."""
