"""The controller interface and its logging record.

A controller sees only the observation, the control period and the chair summaries
(:class:`wheelchair_core.chair_summary.ChairSummary`); it never imports MuJoCo.

Batch-first: :meth:`Controller.reset` takes one chair (unbatched) or a sequence of N chairs
(batched, each with its own parameters); see :class:`Controller`.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

_NAN = math.nan
_ZERO2 = (0.0, 0.0)


@dataclass(frozen=True)
class ControllerRecord:
    """Snapshot of a controller's internals after its last ``act()``, for logging.

    Unbatched (reset with one chair): each field is a Python float, bool or str, and each pair
    a tuple (left, right). Batched (reset with N chairs): each field is a numpy array with
    leading axis N: floats and bools (N,), pairs (N, 2), ``region`` (N,) of "A"/"B"/"C"/"",
    ``missing`` (N, 4) bool.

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

    theta_p: Any = _NAN
    omega_p: Any = _NAN
    omega_f: Any = _NAN
    d_p: Any = _NAN
    d_f: Any = _NAN
    d_wheels: Any = (_NAN, _NAN)
    phi: Any = _NAN
    alpha: Any = _NAN
    speed_m_s: Any = _NAN
    speed_factor: Any = 1.0
    region: Any = ""
    gate: Any = (1.0, 1.0)
    torque_assist: Any = _ZERO2
    torque_assist_commanded: Any = _ZERO2
    torque_gravity: Any = _ZERO2
    torque_lateral: Any = _ZERO2
    torque_total: Any = _ZERO2
    saturated: Any = False
    missing: Any = (False, False, False, False)

    @classmethod
    def from_batch(cls, fields: Mapping[str, np.ndarray], batched: bool) -> ControllerRecord:
        """The record of a batch (each value with leading axis N, copied: the record never
        shares memory with the controller), or, unbatched, of its one chair as Python numbers:
        (1,) → float/bool/str, (1, k) → a tuple."""
        if batched:
            return cls(**{name: np.array(value) for name, value in fields.items()})
        one = {}
        for name, value in fields.items():
            row = value[0].tolist()
            one[name] = tuple(row) if isinstance(row, list) else row
        return cls(**one)


class Controller(ABC):
    """Maps measurements to hub-motor torques, for one chair or a batch of N.

    Call :meth:`reset` before the first :meth:`act` of every episode. Reset with one
    :class:`ChairSummary`, :meth:`act` takes the single env's observation (``encoder`` (2,),
    ``gyro`` (3,), ``accelerometer`` (3,), ``pushrim_torque`` (2,)) and returns (2,); reset with
    a sequence of N summaries (chairs may differ), it takes the same keys with a leading batch
    axis, (N, 2), (N, 3), (N, 3), (N, 2), and returns (N, 2). Chair i of a batch gets exactly
    the numbers it would get alone. An observation of the other kind raises ValueError.
    """

    @abstractmethod
    def reset(self, chair, dt: float) -> None:
        """Prepare for an episode.

        Args:
            chair: the chair summary, or a sequence of them (every physical number comes from
                here).
            dt: control period, s.
        """

    @abstractmethod
    def act(self, observation: Mapping[str, np.ndarray]) -> np.ndarray:
        """Motor torques (left, right), N·m, + forward: (2,) unbatched, (N, 2) batched."""

    @property
    @abstractmethod
    def record(self) -> ControllerRecord:
        """Read-only snapshot of the internals after the last :meth:`act`."""
