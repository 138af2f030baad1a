"""Randomised starting state of the benchmark tasks (pure numpy): rider, push timing, start.

Every draw comes from the env's ``np_random`` after ``reset(seed=...)``, so an episode is a
function of its seed alone. Each range is a nominal value ± a half-width; the half-widths are
multiplied by ``reset_noise_scale`` (Gymnasium MuJoCo convention), so 0 gives the exact nominal
start: the default 75 kg rider, the first push stroke on time, at rest, heading along the path.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from wheelchair_core.errors import ConfigError, check_range
from wheelchair_env.chair_config import RiderConfig


@dataclass(frozen=True)
class Randomization:
    """Half-widths of the uniform draws around the nominal start (at ``reset_noise_scale=1``).

    Attributes:
        nominal_rider: the rider at the centre of the ranges. Default: ``RiderConfig()`` (75 kg).
        rider_mass_kg: ± rider mass, kg. Default 25 kg: 50-100 kg, the span of the ISO 7176-11
            adult test dummies (50, 75, 100 kg). Rider inertias scale with the mass (same shape).
        rider_com_forward_m: ± rider CoM ahead of the axle, m. Default 0.03 m: sitting forward
            or back in the seat (the seat pan is 0.42 m deep; 3 cm is a change in posture, not
            a different chair setup). Rear stability at 100 kg, CoM 3 cm back and 3 cm up stays
            above 8°, more than any task slope (tested).
        rider_com_height_m: ± rider CoM above the axle, m. Default 0.03 m: stature and cushion.
        push_phase_fraction: the first stroke is delayed by U(0, this) push periods. Default
            1.0: any phase of the rider's stroke cycle relative to the controller's start.
        initial_speed_m_s: ± initial rolling speed, m/s, + forward. Default 0.05 m/s: a chair
            that is never exactly still when the controller starts (creep of a released brake).
        initial_heading_rad: ± initial heading from the path direction, rad, + left. Default
            1° (0.0175 rad): how exactly a rider lines up with a path by eye.
    """

    nominal_rider: RiderConfig = field(default_factory=RiderConfig)
    rider_mass_kg: float = 25.0
    rider_com_forward_m: float = 0.03
    rider_com_height_m: float = 0.03
    push_phase_fraction: float = 1.0
    initial_speed_m_s: float = 0.05
    initial_heading_rad: float = math.radians(1.0)

    def __post_init__(self) -> None:
        check_range("randomization.rider_mass_kg", self.rider_mass_kg, 0.0, 50.0, "kg")
        check_range("randomization.rider_com_forward_m", self.rider_com_forward_m, 0.0, 0.1, "m")
        check_range("randomization.rider_com_height_m", self.rider_com_height_m, 0.0, 0.1, "m")
        check_range("randomization.push_phase_fraction", self.push_phase_fraction, 0.0, 1.0)
        check_range("randomization.initial_speed_m_s", self.initial_speed_m_s, 0.0, 0.5, "m/s")
        check_range("randomization.initial_heading_rad", self.initial_heading_rad, 0.0, 0.2,
                    "rad")
        if not isinstance(self.nominal_rider, RiderConfig):
            raise ConfigError("randomization.nominal_rider", self.nominal_rider, "a RiderConfig")
        try:  # every draw is a valid rider iff the extreme ones are (each field's own range)
            self.rider_corners()
        except ConfigError as e:
            raise ConfigError(f"randomization (its extreme {e.field})", e.value,
                              f"ranges around the nominal rider that stay within {e.allowed}"
                              ) from None

    def rider_corners(self) -> list[RiderConfig]:
        """The eight extreme riders of the ranges (scale 1), for stability checks."""
        out = []
        for sm in (-1.0, 1.0):
            for sx in (-1.0, 1.0):
                for sz in (-1.0, 1.0):
                    out.append(self._rider(sm, sx, sz))
        return out

    def _rider(self, um: float, ux: float, uz: float) -> RiderConfig:
        r = self.nominal_rider
        mass = r.mass_kg + um * self.rider_mass_kg
        ratio = mass / r.mass_kg
        return replace(
            r,
            mass_kg=mass,
            com_forward_m=r.com_forward_m + ux * self.rider_com_forward_m,
            com_height_m=r.com_height_m + uz * self.rider_com_height_m,
            pitch_inertia_kgm2=r.pitch_inertia_kgm2 * ratio,
            roll_inertia_kgm2=r.roll_inertia_kgm2 * ratio,
            yaw_inertia_kgm2=r.yaw_inertia_kgm2 * ratio,
        )

    def draw(self, rng: np.random.Generator, scale: float) -> EpisodeDraw:
        """Draw one episode's start; always consumes the same numbers from ``rng``.

        Args:
            rng: the env's generator.
            scale: ``reset_noise_scale`` in [0, 1]; multiplies every half-width.
        """
        u = rng.uniform(-1.0, 1.0, size=6) * scale
        return EpisodeDraw(
            rider=self._rider(u[0], u[1], u[2]),
            push_phase_fraction=0.5 * (u[3] + scale) * self.push_phase_fraction,
            initial_speed_m_s=u[4] * self.initial_speed_m_s,
            initial_heading_rad=u[5] * self.initial_heading_rad,
        )


@dataclass(frozen=True)
class EpisodeDraw:
    """One episode's start.

    Attributes:
        rider: the rider of this episode.
        push_phase_fraction: delay of the first push stroke, in push periods, [0, 1).
        initial_speed_m_s: rolling speed at release, m/s, + forward.
        initial_heading_rad: heading from the path direction at release, rad, + left.
    """

    rider: RiderConfig
    push_phase_fraction: float
    initial_speed_m_s: float
    initial_heading_rad: float
