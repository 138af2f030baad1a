"""Forward speed as a power-assist unit knows it, for the assisted-speed limit (SPEC §4 extension).

Two sources, one per kind of unit:

* :class:`ObserverSpeed` (the paper's controller): v = R·ω̂f from the Kalman observer (SPEC §3),
  which is less noisy and less delayed than any filter of the encoder (the observer tests).
* :class:`EncoderSpeed` (the conventional unit, which has no observer): a first-order low-pass
  filter of the finite difference of the mean hub-encoder angle, v = R·LPF(Δθenc/dt).

Both return m/s, + forward, and NaN when they have never had a valid reading.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

from wheelchair_env.errors import check_range

_INF = math.inf


class SpeedSource(Protocol):
    """The chair's forward speed from what a unit measures."""

    def reset(self, chair, dt: float) -> None:
        """Prepare for ``chair`` (a ChairSummary) at period ``dt`` (s)."""

    def update(self, encoder_left: float, encoder_right: float, estimate) -> float:
        """This step's speed, m/s, + forward (NaN = unknown).

        Args:
            encoder_left: left hub encoder, rad, relative to the frame (NaN = missing).
            encoder_right: right hub encoder, rad (NaN = missing).
            estimate: the observer after this step's update, or None.
        """


class ObserverSpeed:
    """v = R·ω̂f (R from the chair summary, ω̂f from the observer), m/s."""

    def __init__(self) -> None:
        self._radius = math.nan

    def reset(self, chair, dt: float) -> None:
        """Take R from the chair summary."""
        self._radius = chair.wheel_radius_m

    def update(self, encoder_left: float, encoder_right: float, estimate) -> float:
        """R·ω̂f, m/s (NaN without an estimate)."""
        if estimate is None:
            return math.nan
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
        self._radius = math.nan
        self._a = 0.0
        self._dt = 1.0
        self._theta_prev = math.nan
        self._w = math.nan
        self._periods = 1  # periods since the last valid reading

    def reset(self, chair, dt: float) -> None:
        """R from the chair; the filter pole a = exp(−2π fc dt) at period dt (s)."""
        self._radius = chair.wheel_radius_m
        self._a = math.exp(-2.0 * math.pi * self.params.cutoff_hz * dt)
        self._dt = dt
        self._theta_prev = math.nan
        self._w = math.nan
        self._periods = 1

    def update(self, encoder_left: float, encoder_right: float, estimate=None) -> float:
        """Filtered encoder speed, m/s; a missing reading holds the last value (the next valid
        one is differenced over the whole gap)."""
        theta = 0.5 * (encoder_left + encoder_right)
        if theta - theta != 0.0:  # NaN/inf: hold
            self._periods += 1
            return self._radius * self._w
        prev = self._theta_prev
        self._theta_prev = theta
        n = self._periods
        self._periods = 1
        if prev != prev:  # first valid reading: at rest
            self._w = 0.0
        else:
            raw = (theta - prev) / (n * self._dt)
            a = self._a
            self._w = a * self._w + (1.0 - a) * raw
        return self._radius * self._w
