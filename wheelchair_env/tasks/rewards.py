"""Reward terms of the benchmark tasks (pure): each a frozen dataclass with a weight.

A task's reward is the sum of its terms; each term is reported in ``info`` as
``reward_<name>`` (Gymnasium MuJoCo v5 practice), so ``reward == sum(info["reward_*"])``.
Every term reads one :class:`StepView` of N chairs ((N,) arrays, SI units, signs as SPEC §2;
numbers work as a batch of one) and is stateless and elementwise: the episode state it needs
(distance, heading at the start) lives in
:class:`~wheelchair_env.tasks.episode_stats.EpisodeStats`.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from wheelchair_core.errors import check_range


@dataclass(frozen=True)
class StepView:
    """What the reward terms see of one control step of N chairs.

    Attributes:
        delta_distance_m: (N,) distance travelled along the path in this step, m, + forward.
        speed_m_s: (N,) forward speed, m/s, + forward.
        rider_power_w: (N,) positive power of the rider's hand-rim torque, W.
        motor_fraction: (N, 2) (left, right) applied motor torque over the peak torque, in
            [−1, 1] (a pair for one chair).
        heading_drift_rad: (N,) heading minus the heading at the start, rad, + left.
        tipped: (N,) bool, the chair tipped on this step.
        dt: control period, s.
    """

    delta_distance_m: np.ndarray | float
    speed_m_s: np.ndarray | float
    rider_power_w: np.ndarray | float
    motor_fraction: np.ndarray | tuple[float, float]
    heading_drift_rad: np.ndarray | float
    tipped: np.ndarray | bool
    dt: float


class RewardTerm(ABC):
    """One additive reward term; ``name`` gives its ``info`` key ``reward_<name>``."""

    name: ClassVar[str]

    @abstractmethod
    def __call__(self, step: StepView) -> np.ndarray:
        """This term's reward for one step of each chair, (N,) (dimensionless)."""


def _weight(term: str, value: float) -> None:
    check_range(f"{term}.weight", value, 0.0, 1e6)


@dataclass(frozen=True)
class Progress(RewardTerm):
    """``weight · Δdistance``: metres travelled along the path (+ forward, − back).

    Attributes:
        weight: per metre, 1/m. Default 1 (the scale of every other weight).
    """

    name: ClassVar[str] = "progress"
    weight: float = 1.0

    def __post_init__(self) -> None:
        _weight(self.name, self.weight)

    def __call__(self, step: StepView) -> np.ndarray:
        return self.weight * step.delta_distance_m


@dataclass(frozen=True)
class RiderEffort(RewardTerm):
    """``−weight · rider work``: the positive work of the rider's hand-rim torque.

    Attributes:
        weight: per joule, 1/J. Default 0.01 (as ``WheelchairSlope-v0``): level propulsion at
            1 m/s costs 30-60 W (van der Woude et al. 2001), 0.3-0.6 reward/s against 1/s of
            progress.
    """

    name: ClassVar[str] = "rider_effort"
    weight: float = 0.01

    def __post_init__(self) -> None:
        _weight(self.name, self.weight)

    def __call__(self, step: StepView) -> np.ndarray:
        return -self.weight * step.rider_power_w * step.dt


@dataclass(frozen=True)
class Tip(RewardTerm):
    """``−penalty`` once, on the step the chair falls (``info["tipped"]``: backwards past
    θtip, or forwards onto the footrest; the episode then terminates).

    Attributes:
        penalty: dimensionless. Default 100: more than any task's attainable progress, so no
            return earned before a fall outweighs it.
    """

    name: ClassVar[str] = "tip"
    penalty: float = 100.0

    def __post_init__(self) -> None:
        check_range("tip.penalty", self.penalty, 0.0, 1e6)

    def __call__(self, step: StepView) -> np.ndarray:
        return np.where(step.tipped, -self.penalty, 0.0)


@dataclass(frozen=True)
class Rollback(RewardTerm):
    """``−weight · max(0, −Δdistance)``: backward travel, charged on top of lost progress.

    Attributes:
        weight: per metre rolled back, 1/m. Default 1: rolling back costs twice what going
            forward earns (a roll-back between pushes is what the rider fears most, SPEC §1).
    """

    name: ClassVar[str] = "rollback"
    weight: float = 1.0

    def __post_init__(self) -> None:
        _weight(self.name, self.weight)

    def __call__(self, step: StepView) -> np.ndarray:
        return -self.weight * np.maximum(0.0, -np.asarray(step.delta_distance_m))


@dataclass(frozen=True)
class Creep(RewardTerm):
    """``−weight · |Δdistance|``: any motion along the path, forward or back (holding still).

    Attributes:
        weight: per metre, 1/m. Default 1.
    """

    name: ClassVar[str] = "creep"
    weight: float = 1.0

    def __post_init__(self) -> None:
        _weight(self.name, self.weight)

    def __call__(self, step: StepView) -> np.ndarray:
        return -self.weight * np.abs(step.delta_distance_m)


@dataclass(frozen=True)
class MotorEffort(RewardTerm):
    """``−weight · ½(uL² + uR²) · dt``, u = motor torque / peak torque.

    Attributes:
        weight: per second at full torque on both motors, 1/s. Default 1: holding a 100 kg
            chair on a 1:12 ramp takes u ≈ 0.31 per wheel, ≈ 0.1 per second, about a tenth of
            what 1 m of creep costs in ``WheelchairHoldOnHill-v0``.
    """

    name: ClassVar[str] = "motor_effort"
    weight: float = 1.0

    def __post_init__(self) -> None:
        _weight(self.name, self.weight)

    def __call__(self, step: StepView) -> np.ndarray:
        u = np.asarray(step.motor_fraction)
        return -self.weight * 0.5 * (u[..., 0] * u[..., 0] + u[..., 1] * u[..., 1]) * step.dt


@dataclass(frozen=True)
class Overspeed(RewardTerm):
    """``−weight · max(0, |v| − safe_speed) · dt``: time-integrated excess speed.

    Attributes:
        weight: per (m/s over the limit)·s, s/m·(1/s). Default 10: 0.5 m/s over the limit for
            1 s costs 5, about the progress of the whole safe descent.
        safe_speed_m_s: m/s. Default 1.5 m/s: a brisk walk (5.4 km/h), below the 6 km/h limit
            of class-A (indoor) powered chairs in EN 12184.
    """

    name: ClassVar[str] = "overspeed"
    weight: float = 10.0
    safe_speed_m_s: float = 1.5

    def __post_init__(self) -> None:
        _weight(self.name, self.weight)
        check_range("overspeed.safe_speed_m_s", self.safe_speed_m_s, 0.0, 10.0, "m/s",
                    low_inclusive=False)

    def __call__(self, step: StepView) -> np.ndarray:
        return (-self.weight * np.maximum(0.0, np.abs(step.speed_m_s) - self.safe_speed_m_s)
                * step.dt)


@dataclass(frozen=True)
class Heading(RewardTerm):
    """``−weight · |heading drift| · dt``: time-integrated turning away from the start heading.

    Attributes:
        weight: per rad·s, 1/(rad·s). Default 10: a 3° (0.05 rad) drift held for 10 s costs 5,
            about half the progress of the episode.
    """

    name: ClassVar[str] = "heading"
    weight: float = 10.0

    def __post_init__(self) -> None:
        _weight(self.name, self.weight)

    def __call__(self, step: StepView) -> np.ndarray:
        return -self.weight * np.abs(step.heading_drift_rad) * step.dt
