"""Conversion of the env's observation into the signals the paper's observer uses (SPEC §2, §3).

This module is the ONE place where frame axes are mapped to the paper's symbols.

Frame axes (the IMU site sits on the rear-axle centre of the frame body): x forward, y left,
z up. Derivations:

* **Pitch rate.** A right-handed rotation about +y by +θ maps the frame's x axis
  (1, 0, 0) to (cos θ, 0, −sin θ): the nose goes *down*. Nose-up pitch is therefore a rotation
  about −y, and ``ωp = −gyro[1]`` (rad/s, + nose-up).
* **Forward specific force.** The accelerometer reads f = a − g_vec. At rest on a slope the frame
  is pitched nose-up by γ; in world axes f = (0, 0, +g) and the frame x axis is (cos γ, 0, sin γ),
  so ``a_x = g sin θp``; rolling adds R ω̇f cos θp. This is SPEC's
  ``a_x = R ω̇f cos θp + g sin θp`` with a_x = ``accelerometer[0]`` unchanged.
* **Encoder.** The encoder is the hinge angle of the wheel relative to the frame about +y. Rolling
  forward is a rotation of the wheel about +y (its top moves forward), so θf (absolute, rolling)
  adds +θf; the frame pitched nose-up by θp is at −θp about +y, so the relative angle is
  ``θ_enc = θf − (−θp) = θf + θp``. A nose-up pitch with the wheel still in the world *advances*
  the encoder: :data:`ENCODER_PITCH_SIGN` = +1. (SPEC §3 writes "moves by −Δθp"; the derivation
  above, and the MJCF hinge axis ``0 1 0``, give +Δθp. The sign is kept in this one constant.)
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

#: Sign s in θ_enc = θf + s·θp for an encoder that reads the wheel relative to the frame
#: (derivation in the module docstring). Dimensionless.
ENCODER_PITCH_SIGN = 1.0

#: The observation's keys and the length of each one's last axis.
OBSERVATION_SHAPES: dict[str, int] = {"encoder": 2, "gyro": 3, "accelerometer": 3,
                                      "pushrim_torque": 2}


@dataclass(slots=True)
class Signals:
    """One sample of the signals the controllers use for N chairs, in the paper's symbols.

    A reading that is not finite (NaN or ±inf) is missing; every consumer tests with
    ``np.isfinite``.

    Attributes:
        gyro_pitch_rate: ωp from the gyro, rad/s, + nose-up, (N,).
        encoder: wheel angles relative to the frame, rad, (N, 2) (left, right), + forward.
        accel_forward: a_x, m/s², frame forward axis, (N,).
        push: rider's hand-rim torques, N·m, (N, 2) (left, right), + forward; a missing value
            reads 0 (no assistance on an unknown push is the safe choice).
        push_missing: (N,) whether either push reading was NaN/inf (and replaced by 0).
    """

    gyro_pitch_rate: np.ndarray
    encoder: np.ndarray
    accel_forward: np.ndarray
    push: np.ndarray
    push_missing: np.ndarray


def _finite_or_nan(value: float) -> float:
    return value if math.isfinite(value) else math.nan


def read_signals(observation: Mapping[str, np.ndarray], n: int, batched: bool) -> Signals:
    """:class:`Signals` of N chairs from an env observation (the one reading of the sensors).

    Args:
        observation: ``encoder``, ``gyro``, ``accelerometer``, ``pushrim_torque``; shapes
            (2,), (3,), (3,), (2,) unbatched, (N, 2), (N, 3), (N, 3), (N, 2) batched.
        n: N, the number of chairs (1 unbatched).
        batched: whether the observation has the batch axis.

    Raises:
        ValueError: when an entry's shape is not the one expected (an unbatched observation
            given to a batched controller with N > 1, or the reverse).
    """
    arrays = []
    for key, width in OBSERVATION_SHAPES.items():
        value = np.asarray(observation[key], dtype=float)
        expected = (n, width) if batched else (width,)
        if value.shape != expected:
            mode = f"batched over N = {n} chairs" if batched else "unbatched (one chair)"
            raise ValueError(f"observation[{key!r}] has shape {value.shape}; the controller "
                             f"was reset {mode} and expects {expected}")
        arrays.append(value if batched else value[None])
    encoder, gyro, accel, push = arrays
    push_finite = np.isfinite(push)
    if np.logical_and.reduce(push_finite, axis=None):  # the usual case: nothing to replace
        push_missing = np.zeros(n, dtype=bool)
    else:
        push = np.where(push_finite, push, 0.0)
        push_missing = ~(push_finite[:, 0] & push_finite[:, 1])
    return Signals(gyro_pitch_rate=-gyro[:, 1],  # ωp = −gyro[1]
                   encoder=encoder,
                   accel_forward=accel[:, 0],  # a_x
                   push=push, push_missing=push_missing)


@dataclass(frozen=True)
class Measurements:
    """One chair's sample of :class:`Signals` as Python numbers (for tests and examples).

    Attributes:
        gyro_pitch_rate: ωp from the gyro, rad/s, + nose-up (NaN if missing).
        encoder: wheel angles relative to the frame, rad, (left, right), + forward (NaN if missing).
        accel_forward: a_x, m/s², frame forward axis (NaN if missing).
        push: rider's hand-rim torques, N·m, (left, right), + forward; a missing value reads 0.
        push_missing: whether either push reading was NaN/inf (and replaced by 0).
    """

    gyro_pitch_rate: float
    encoder: tuple[float, float]
    accel_forward: float
    push: tuple[float, float]
    push_missing: bool


def read_measurements(observation: Mapping[str, np.ndarray]) -> Measurements:
    """:class:`Measurements` of one chair's (unbatched) observation, by :func:`read_signals`.

    Non-finite readings become NaN ("missing"); a non-finite push reads as 0 N·m and sets
    ``push_missing``.
    """
    s = read_signals(observation, 1, False)
    el, er = (_finite_or_nan(v) for v in s.encoder[0].tolist())
    pl, pr = s.push[0].tolist()
    return Measurements(gyro_pitch_rate=_finite_or_nan(float(s.gyro_pitch_rate[0])),
                        encoder=(el, er), accel_forward=_finite_or_nan(float(s.accel_forward[0])),
                        push=(pl, pr), push_missing=bool(s.push_missing[0]))
