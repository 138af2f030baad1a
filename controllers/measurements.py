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


def pitch_rate_from_gyro(gyro: np.ndarray) -> float:
    """ωp from the frame gyro, rad/s, + nose-up: ``−gyro[1]`` (module docstring)."""
    return -float(gyro[1])


def forward_specific_force(accelerometer: np.ndarray) -> float:
    """a_x of SPEC §3, m/s² (frame forward axis): ``accelerometer[0]``."""
    return float(accelerometer[0])


@dataclass(frozen=True)
class Measurements:
    """One sample of the signals the controllers use, in the paper's symbols.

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


def _finite_or_nan(value: float) -> float:
    return value if math.isfinite(value) else math.nan


def read_signals(observation: Mapping[str, np.ndarray]
                 ) -> tuple[float, float, float, float, float, float, bool]:
    """The same readings as :func:`read_measurements` as plain floats (the controllers' hot path).

    Returns:
        (ωp from the gyro, encoder left, encoder right, a_x, push left, push right,
        push_missing), units and NaN/0 rules as in :class:`Measurements`.
    """
    w = -observation["gyro"].item(1)  # pitch_rate_from_gyro
    el, er = observation["encoder"].tolist()  # one call for both wheels
    a = observation["accelerometer"].item(0)  # forward_specific_force
    s = w + el + er + a
    if s - s != 0.0:  # some reading is NaN/inf (inf − inf and NaN compare unequal)
        w, el, er, a = (_finite_or_nan(w), _finite_or_nan(el), _finite_or_nan(er),
                        _finite_or_nan(a))
    pl, pr = observation["pushrim_torque"].tolist()
    s = pl + pr
    push_missing = s - s != 0.0
    if push_missing:
        pl = pl if math.isfinite(pl) else 0.0
        pr = pr if math.isfinite(pr) else 0.0
    return w, el, er, a, pl, pr, push_missing


def measurements_from_signals(signals: tuple) -> Measurements:
    """:class:`Measurements` from the tuple of :func:`read_signals`."""
    w, el, er, a, pl, pr, missing = signals
    return Measurements(gyro_pitch_rate=w, encoder=(el, er), accel_forward=a, push=(pl, pr),
                        push_missing=missing)


def read_measurements(observation: Mapping[str, np.ndarray]) -> Measurements:
    """Extract :class:`Measurements` from an env observation dict.

    Non-finite readings become NaN ("missing"); a non-finite push reads as 0 N·m (no assistance on
    an unknown push is the safe choice) and sets ``push_missing``.

    Args:
        observation: the env's observation with keys ``encoder`` (2,), ``gyro`` (3,),
            ``accelerometer`` (3,), ``pushrim_torque`` (2,).
    """
    enc = observation["encoder"]
    push = observation["pushrim_torque"]
    pl, pr = float(push[0]), float(push[1])
    push_missing = not (math.isfinite(pl) and math.isfinite(pr))
    if push_missing:
        pl = pl if math.isfinite(pl) else 0.0
        pr = pr if math.isfinite(pr) else 0.0
    return Measurements(
        gyro_pitch_rate=_finite_or_nan(pitch_rate_from_gyro(observation["gyro"])),
        encoder=(_finite_or_nan(float(enc[0])), _finite_or_nan(float(enc[1]))),
        accel_forward=_finite_or_nan(forward_specific_force(observation["accelerometer"])),
        push=(pl, pr),
        push_missing=push_missing,
    )
