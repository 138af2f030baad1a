"""Sensor faults injected by :class:`wheelchair_env.sensors.SensorSuite` (pure numpy, no MuJoCo).

A fault is a frozen, validated dataclass that names a sensor ``channel``, an optional axis
``index`` (``None`` = every axis of the channel) and an active window ``start_s <= t < end_s``
(simulation time, s; ``end_s`` defaults to ``inf``). The faults themselves hold no state; the
suite keeps what a fault needs to remember (the value a :class:`Stuck` sensor holds).

Channels and their axes (SPEC §3, frame axes x forward, y left, z up):

============== ===== ==================================================
channel        axes  unit
============== ===== ==================================================
encoder        2     rad (left, right)
gyro           3     rad/s (x, y, z)
accelerometer  3     m/s² (x, y, z)
pushrim_torque 2     N·m (left, right)
============== ===== ==================================================

Order of application inside :meth:`SensorSuite.measure` (after the configured noise):

1. additive faults, :class:`BiasStep` and :class:`NoiseBurst`, in the order they are listed
   in ``SensorConfig.faults`` (each burst draws its samples from the suite's generator);
2. encoder quantisation, then saturation at the full scale (so a bias can saturate a sensor);
3. :class:`Stuck`: the chosen axes repeat the value they had at the last sample before
   ``start_s``;
4. :class:`Dropout`: the chosen axes read ``NaN``.

``NaN`` means "no measurement". It lies outside the observation ``Box`` on purpose, so that an
agent or a test notices it; consumers (the observer) must treat ``NaN`` as a missing sample.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

from wheelchair_core.errors import ConfigError, check_choice, check_range

#: Number of axes of each sensor channel, in observation order.
CHANNEL_SIZES: Mapping[str, int] = MappingProxyType(
    {"encoder": 2, "gyro": 3, "accelerometer": 3, "pushrim_torque": 2}
)
#: The channel names, in observation order.
CHANNELS: tuple[str, ...] = tuple(CHANNEL_SIZES)

#: Default start of the paper's gyro noise injection, s (SPEC §7: "gyro noise injected at
#: t = 10 s").
GYRO_BURST_START_S = 10.0
#: Default extra gyro noise of the burst, rad/s: 10× the default white noise of
#: :class:`~wheelchair_env.sensors.SensorConfig` (0.005 rad/s), so that the burst is obvious in a
#: plot while staying far inside the gyro full scale.
GYRO_BURST_STD_RAD_S = 0.05


class Fault:
    """Common part of every fault: channel, axis and active window.

    Attributes (set by each subclass dataclass):
        channel: one of :data:`CHANNELS`.
        start_s: first time the fault is active, s (≥ 0).
        end_s: the fault is active while ``t < end_s``, s (> start_s; may be ``inf``).
        index: axis of the channel, 0-based, or ``None`` for all axes.
    """

    channel: str
    start_s: float
    end_s: float
    index: int | None

    def _check_common(self) -> None:
        """Validate channel, index and window; raise :class:`ConfigError` naming the field."""
        name = type(self).__name__
        check_choice(f"{name}.channel", self.channel, CHANNELS)
        check_range(f"{name}.start_s", self.start_s, 0.0, math.inf, "s", high_inclusive=False)
        check_range(f"{name}.end_s", self.end_s, self.start_s, math.inf, "s", low_inclusive=False)
        if self.index is not None:
            n = CHANNEL_SIZES[self.channel]
            if isinstance(self.index, bool) or not isinstance(self.index, int):
                raise ConfigError(f"{name}.index", self.index, f"None or an integer 0 to {n - 1}")
            check_range(f"{name}.index", self.index, 0, n - 1)

    def active(self, t: float) -> bool:
        """Whether the fault acts at time ``t`` (s): ``start_s <= t < end_s``."""
        return self.start_s <= t < self.end_s

    def axes(self) -> tuple[int, int]:
        """The half-open axis range ``(first, stop)`` of the channel this fault touches."""
        if self.index is None:
            return 0, CHANNEL_SIZES[self.channel]
        return self.index, self.index + 1


@dataclass(frozen=True)
class NoiseBurst(Fault):
    """Extra zero-mean white Gaussian noise on top of the configured noise.

    Attributes:
        channel: sensor channel (default ``"gyro"``).
        start_s: burst start, s (default 10 s: the paper's gyro noise injection, SPEC §7).
        std: standard deviation of the extra noise per sample, in the channel's unit
            (default 0.05 rad/s: see :data:`GYRO_BURST_STD_RAD_S`).
        end_s: burst end, s (default ``inf``).
        index: axis, or ``None`` for all axes.
    """

    channel: str = "gyro"
    start_s: float = GYRO_BURST_START_S
    std: float = GYRO_BURST_STD_RAD_S
    end_s: float = math.inf
    index: int | None = None

    def __post_init__(self) -> None:
        self._check_common()
        check_range("NoiseBurst.std", self.std, 0.0, math.inf, high_inclusive=False)


@dataclass(frozen=True)
class BiasStep(Fault):
    """A constant offset added from ``start_s`` (e.g. a gyro whose zero rate jumps).

    Attributes:
        channel: sensor channel.
        start_s: time of the step, s.
        bias: offset, in the channel's unit (rad, rad/s, m/s² or N·m), any finite sign.
        end_s: the offset disappears at ``end_s``, s (default ``inf``: it stays).
        index: axis, or ``None`` for all axes.
    """

    channel: str
    start_s: float
    bias: float
    end_s: float = math.inf
    index: int | None = None

    def __post_init__(self) -> None:
        self._check_common()
        check_range("BiasStep.bias", self.bias, -math.inf, math.inf,
                    low_inclusive=False, high_inclusive=False)


@dataclass(frozen=True)
class _WindowFault(Fault):
    """A fault that only has a channel, an axis and a time window (``Stuck``, ``Dropout``)."""

    channel: str
    start_s: float
    end_s: float = math.inf
    index: int | None = None

    def __post_init__(self) -> None:
        self._check_common()


@dataclass(frozen=True)
class Stuck(_WindowFault):
    """The reading freezes: from ``start_s`` the chosen axes repeat the last good value.

    "Last good value" is the reading (after noise, quantisation and saturation) of the last
    sample before ``start_s``; if the fault is already active at the first sample after
    ``reset``, that first sample is held. The sensor recovers at ``end_s``.

    Attributes:
        channel: sensor channel.
        start_s: time the sensor freezes, s.
        end_s: time it recovers, s (default ``inf``).
        index: axis, or ``None`` for all axes.
    """


@dataclass(frozen=True)
class Dropout(_WindowFault):
    """The chosen axes read ``NaN`` ("no measurement") while the fault is active.

    ``NaN`` lies outside the observation ``Box`` on purpose; consumers treat it as missing.

    Attributes:
        channel: sensor channel.
        start_s: time the signal is lost, s.
        end_s: time it comes back, s (default ``inf``).
        index: axis, or ``None`` for all axes.
    """


def gyro_noise_burst(
    start_s: float = GYRO_BURST_START_S,
    std_rad_s: float = GYRO_BURST_STD_RAD_S,
    end_s: float = math.inf,
    index: int | None = None,
) -> NoiseBurst:
    """The paper's experiment: extra white noise on the gyro from ``start_s`` (SPEC §3, §7).

    Args:
        start_s: burst start, s (default 10 s).
        std_rad_s: extra noise per sample, rad/s (default 0.05 rad/s).
        end_s: burst end, s (default ``inf``).
        index: gyro axis (0 x roll, 1 y pitch, 2 z yaw) or ``None`` for all three.
    """
    return NoiseBurst("gyro", start_s, std_rad_s, end_s, index)
