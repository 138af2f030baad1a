"""A synthetic chair and the observer's own linear plant, for tests, examples and benchmarks.

Nothing here is used by the controllers themselves.
"""

from __future__ import annotations

import math

import numpy as np

from controllers.linear_model import (
    ACC,
    D_F,
    D_P,
    ENC,
    GYRO,
    THETA_F,
    THETA_P,
    AxisParameters,
    continuous_model,
    discretize,
)
from controllers.measurements import ENCODER_PITCH_SIGN
from wheelchair_core.chair_summary import ChairSummary


def synthetic_chair(**overrides) -> ChairSummary:
    """A realistic adult chair + rider (not the env's model), SI units.

    R 0.305 m (24-inch wheel); wheels 11 kg together with J_M 0.3 kg·m² and B_M 0.5 N·m·s/rad;
    body 89 kg (75 kg rider + 14 kg frame) with CoM 0.15 m ahead of and 0.40 m above the axle,
    J_m 8 kg·m²; 40 N·m peak hub torque per wheel; 0.56 m track.
    """
    values = dict(wheel_radius_m=0.305, track_width_m=0.56, wheel_mass_kg=11.0,
                  wheel_inertia_kgm2=0.3, wheel_damping_nms=0.5, body_mass_kg=89.0,
                  body_pitch_inertia_kgm2=8.0, pitch_damping_nms=0.5, com_forward_m=0.15,
                  com_height_m=0.40, caster_base_m=0.46, peak_motor_torque_nm=40.0,
                  gravity_m_s2=9.81, total_mass_kg=100.0, static_stability_braked_rad=0.2)
    values.update(overrides)
    return ChairSummary(**values)


class LinearPlant:
    """The observer's linear model as a plant, exact at period dt, disturbances as inputs.

    Produces env-like observations (frame-axis gyro and accelerometer, relative encoders,
    pushrim torque) with optional white noise and encoder quantisation.

    Args:
        chair: ChairSummary.
        dt: period, s.
        gyro_std: gyro white noise, rad/s.
        accel_std: accelerometer white noise, m/s².
        counts_per_rev: encoder resolution (0 = none).
        seed: random seed.
    """

    def __init__(self, chair: ChairSummary, dt: float, gyro_std: float = 0.0,
                 accel_std: float = 0.0, counts_per_rev: int = 0, seed: int = 0) -> None:
        axis = AxisParameters.from_chair(chair)
        A, B, C, D = continuous_model(axis, "relative")
        self.F, G = discretize(A, B, dt)
        self.G = G[:, 0]
        self.C, self.D = C, D[:, 0]
        self.dt = dt
        self.x = np.zeros(6)
        self.gyro_std, self.accel_std = gyro_std, accel_std
        self.q = 2.0 * math.pi / counts_per_rev if counts_per_rev else 0.0
        self.rng = np.random.default_rng(seed)
        self.push = (0.0, 0.0)
        self.last_u = 0.0

    def observe(self) -> dict[str, np.ndarray]:
        """Observation after the last step (push = the one applied over that step)."""
        y = self.C @ self.x + self.D * self.last_u
        gyro = y[GYRO] + self.gyro_std * self.rng.standard_normal()
        acc = y[ACC] + self.accel_std * self.rng.standard_normal()
        enc = y[ENC]
        if self.q:
            enc = self.q * np.round(enc / self.q)
        return {"encoder": np.array([enc, enc]), "gyro": np.array([0.0, -gyro, 0.0]),
                "accelerometer": np.array([acc, 0.0, 9.81]),
                "pushrim_torque": np.array(self.push)}

    def step(self, motor: np.ndarray, push: tuple[float, float] = (0.0, 0.0),
             d_f: float = 0.0, d_p: float = 0.0) -> None:
        """Hold motor (2,) + push (2,) torques, N·m, and disturbances (N·m) for one period."""
        self.x[D_F], self.x[D_P] = d_f, d_p
        u = float(motor[0] + motor[1] + push[0] + push[1])
        self.x = self.F @ self.x + self.G * u
        self.push = push
        self.last_u = u

    @property
    def encoder_true(self) -> float:
        """θf + s·θp, rad (noise-free relative encoder)."""
        return self.x[THETA_F] + ENCODER_PITCH_SIGN * self.x[THETA_P]
