"""Forward speed as a power-assist unit knows it, for the assisted-speed limit (SPEC §4 extension).

Two sources, one per kind of unit:

* :class:`ObserverSpeed` (the paper's controller): v = R·ω̂f from the Kalman observer (SPEC §3),
  which is less noisy and less delayed than any filter of the encoder (the observer tests).
* :class:`EncoderSpeed` (the conventional unit, which has no observer): a first-order low-pass
  filter of the finite difference of the mean hub-encoder angle, v = R·LPF(Δθenc/dt).

Both return m/s, + forward, (N,) for N chairs, and NaN when they have never had a valid reading.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from controllers.batch_math import as_chairs, per_chair
from wheelchair_core.errors import check_range

_INF = math.inf


class SpeedSource(Protocol):
    """The chairs' forward speed from what a unit measures."""

    def reset(self, chair, dt: float) -> None:
        """Prepare for ``chair`` (a ChairSummary or a sequence of N) at period ``dt`` (s)."""

    def update(self, encoder: np.ndarray, estimate) -> np.ndarray:
        """This step's speed, m/s, + forward, (N,) (NaN = unknown).

        Args:
            encoder: (left, right) hub encoders, rad, relative to the frame, (N, 2)
                (NaN = missing).
            estimate: the observer after this step's update, or None.
        """


class ObserverSpeed:
    """v = R·ω̂f (R from the chair summaries, ω̂f from the observer), m/s."""

    def __init__(self) -> None:
        self._radius = np.full(1, math.nan)

    def reset(self, chair, dt: float) -> None:
        """Take R from the chair summaries."""
        self._radius = per_chair(as_chairs(chair)[0], "wheel_radius_m")

    def update(self, encoder: np.ndarray, estimate) -> np.ndarray:
        """R·ω̂f, m/s (NaN without an estimate)."""
        if estimate is None:
            return self._radius * math.nan
        return self._radius * estimate.omega_f


@dataclass(frozen=True)
class EncoderSpeedParams:
    """The conventional unit's speed filter.

    Attributes:
        cutoff_hz: corner frequency of the first-order low-pass filter on the encoder's finite
            difference, Hz. Default 2 Hz (τ = 80 ms). Reason: a 1024-count hub encoder
            (``SensorConfig.encoder_counts_per_rev``) has a quantum q = 6.1 mrad; one period's
            difference reads ±q/dt = ±6 rad/s (±1.9 m/s) of noise at 1 kHz, and a filter of
            time constant τ leaves an error of the order of q·R/τ ≈ 0.02 m/s, well inside the
            0.47 m/s taper of :class:`~controllers.assistance.AssistSpeedLimit`. A faster
            filter (≥ 10 Hz, τ ≤ 16 ms) leaves ≥ 0.1 m/s of count noise on the limit; a slower
            one lets the chair overshoot the limit by a push's speed gain (≈ 0.3 m/s per
            stroke at 1 Hz) before the taper answers. The limit only needs the stroke-to-stroke
            speed, so 80 ms of lag costs nothing. The encoder reads the wheel relative to the
            frame, so the filtered value also holds R·ωp (a 1 rad/s lift reads 0.3 m/s for its
            duration, attenuated by the filter): a conventional unit has no pitch sensor to
            remove it.
    """

    cutoff_hz: float = 2.0

    def __post_init__(self) -> None:
        check_range("cutoff_hz", self.cutoff_hz, 0.0, _INF, "Hz", low_inclusive=False)


class EncoderSpeed:
    """R · LPF(finite difference of the mean encoder angle), m/s (module docstring).

    Args:
        params: :class:`EncoderSpeedParams`.
    """

    def __init__(self, params: EncoderSpeedParams | None = None) -> None:
        self.params = params if params is not None else EncoderSpeedParams()
        self._a = 0.0
        self._dt = 1.0
        self._start(np.full(1, math.nan))

    def _start(self, radius: np.ndarray) -> None:
        self._radius = radius
        self._theta_prev = np.full(len(radius), math.nan)  # the last valid angle, rad
        self._w = np.full(len(radius), math.nan)  # the filtered speed, rad/s
        self._periods = np.ones(len(radius))  # periods since the last valid reading

    def reset(self, chair, dt: float) -> None:
        """R from the chairs; the filter pole a = exp(−2π fc dt) at period dt (s)."""
        self._a = math.exp(-2.0 * math.pi * self.params.cutoff_hz * dt)
        self._dt = dt
        self._start(per_chair(as_chairs(chair)[0], "wheel_radius_m"))

    def update(self, encoder: np.ndarray, estimate=None) -> np.ndarray:
        """Filtered encoder speed, m/s, (N,); a missing reading holds the last value (the next
        valid one is differenced over the whole gap); the first valid one reads "at rest".

        Args:
            encoder: (left, right) encoder angles, rad, (N, 2) (one chair: (2,) or (1, 2)).
            estimate: unused (the conventional unit has no observer).
        """
        encoder = np.reshape(encoder, (-1, 2))
        theta = 0.5 * (encoder[:, 0] + encoder[:, 1])
        valid = np.isfinite(theta)
        a = self._a
        raw = (theta - self._theta_prev) / (self._periods * self._dt)
        filtered = np.where(np.isnan(self._theta_prev), 0.0, a * self._w + (1.0 - a) * raw)
        self._w = np.where(valid, filtered, self._w)
        self._theta_prev = np.where(valid, theta, self._theta_prev)
        self._periods = np.where(valid, 1.0, self._periods + 1.0)
        return self._radius * self._w
