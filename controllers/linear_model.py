"""The observer's linear plant (SPEC §3, eq. 2 and 5) and its exact discretisation.

State x = (ωp, ωf, θp, θf, dp, df): pitch rate (rad/s, + nose-up), mean wheel rate (rad/s,
+ forward), pitch (rad), mean wheel angle (rad, absolute: vf = R ωf), pitch and wheel-axis
disturbances (N·m, random walks). Input u = τf, total drive torque on both wheels (human +
motor), N·m, + forward. Measurements y = (gyro ωp, encoder, forward specific force a_x).

    Jf ω̇f = −Bf ωf + τf + df        θ̇f = ωf       ḋf = 0
    Jp ω̇p = −Bp ωp + dp             θ̇p = ωp       ḋp = 0

Encoder row, selectable (:data:`ENCODER_FORMS`):

* ``"paper"``: y_enc = θf (the paper's eq. 5).
* ``"relative"``: y_enc = θf + s·θp, s = :data:`~controllers.measurements.ENCODER_PITCH_SIGN`
  (= +1): the physically honest hinge angle of the wheel relative to the frame.

Cost of the paper's form when the frame pitches (a wheelie): the filter reads the pitch motion as
wheel rotation, so ω̂f is biased by about +s·ωp (≈ +1 rad/s, i.e. 0.3 m/s, for a brisk lift), θ̂f
by +s·Δθp, and the spurious wheel acceleration s·ω̇p leaks into d̂f as about Jf·s·ω̇p; the
accelerometer, which does not see it, partly pulls the estimate back, so the errors are transient
while the pitch moves. Tests quantify it in closed loop.

Discretisation is exact for a zero-order-held input: [F G; 0 I] = expm([A B; 0 0]·dt), and the
process noise by Van Loan's method: expm([−A Qc; 0 Aᵀ]·dt) = [· F⁻¹Qd; 0 Fᵀ].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm

from controllers.measurements import ENCODER_PITCH_SIGN
from wheelchair_core.errors import check_choice, check_range

#: Allowed encoder measurement equations.
ENCODER_FORMS: tuple[str, ...] = ("relative", "paper")

#: State indices.
OMEGA_P, OMEGA_F, THETA_P, THETA_F, D_P, D_F = range(6)
#: Measurement indices.
GYRO, ENC, ACC = range(3)


@dataclass(frozen=True)
class AxisParameters:
    """Physical numbers of the observer model, SI units (from :class:`ChairSummary`).

    Attributes:
        wheel_inertia_kgm2: Jf, kg·m².
        wheel_damping_nms: Bf, N·m·s/rad.
        pitch_inertia_kgm2: Jp, kg·m².
        pitch_damping_nms: Bp, N·m·s/rad.
        wheel_radius_m: R, m.
        gravity_m_s2: g, m/s².
    """

    wheel_inertia_kgm2: float
    wheel_damping_nms: float
    pitch_inertia_kgm2: float
    pitch_damping_nms: float
    wheel_radius_m: float
    gravity_m_s2: float

    def __post_init__(self) -> None:
        inf = float("inf")
        check_range("wheel_inertia_kgm2", self.wheel_inertia_kgm2, 0.0, inf, "kg·m²",
                    low_inclusive=False)
        check_range("wheel_damping_nms", self.wheel_damping_nms, 0.0, inf, "N·m·s/rad")
        check_range("pitch_inertia_kgm2", self.pitch_inertia_kgm2, 0.0, inf, "kg·m²",
                    low_inclusive=False)
        check_range("pitch_damping_nms", self.pitch_damping_nms, 0.0, inf, "N·m·s/rad")
        check_range("wheel_radius_m", self.wheel_radius_m, 0.0, inf, "m", low_inclusive=False)
        check_range("gravity_m_s2", self.gravity_m_s2, 0.0, inf, "m/s²", low_inclusive=False)

    @classmethod
    def from_chair(cls, chair) -> AxisParameters:
        """Take Jf, Bf, Jp, Bp, R, g from a :class:`ChairSummary`."""
        return cls(chair.wheel_axis_inertia_kgm2, chair.wheel_axis_damping_nms,
                   chair.pitch_axis_inertia_kgm2, chair.pitch_axis_damping_nms,
                   chair.wheel_radius_m, chair.gravity_m_s2)


def continuous_model(p: AxisParameters, encoder_form: str = "relative"):
    """Continuous matrices (A, B, C, D) of SPEC §3 eq. 2 and 5.

    Returns:
        A (6, 6), B (6, 1), C (3, 6), D (3, 1) as float arrays.
    """
    check_choice("encoder_form", encoder_form, ENCODER_FORMS)
    jf, bf, jp, bp = (p.wheel_inertia_kgm2, p.wheel_damping_nms,
                      p.pitch_inertia_kgm2, p.pitch_damping_nms)
    r, g = p.wheel_radius_m, p.gravity_m_s2
    A = np.zeros((6, 6))
    A[OMEGA_P, OMEGA_P] = -bp / jp  # Jp ω̇p = −Bp ωp + dp
    A[OMEGA_P, D_P] = 1.0 / jp
    A[OMEGA_F, OMEGA_F] = -bf / jf  # Jf ω̇f = −Bf ωf + τf + df
    A[OMEGA_F, D_F] = 1.0 / jf
    A[THETA_P, OMEGA_P] = 1.0
    A[THETA_F, OMEGA_F] = 1.0
    B = np.zeros((6, 1))
    B[OMEGA_F, 0] = 1.0 / jf
    C = np.zeros((3, 6))
    C[GYRO, OMEGA_P] = 1.0
    C[ENC, THETA_F] = 1.0
    if encoder_form == "relative":
        C[ENC, THETA_P] = ENCODER_PITCH_SIGN
    # a_x ≈ R ω̇f + g θp = R(−Bf ωf + τf + df)/Jf + g θp
    C[ACC, OMEGA_F] = -r * bf / jf
    C[ACC, THETA_P] = g
    C[ACC, D_F] = r / jf
    D = np.zeros((3, 1))
    D[ACC, 0] = r / jf
    return A, B, C, D


def discretize(A: np.ndarray, B: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order-hold discretisation: (F, G) with [F G; 0 I] = expm([A B; 0 0]·dt).

    Args:
        A: (n, n) continuous state matrix, 1/s.
        B: (n, m) continuous input matrix.
        dt: sample period, s (> 0).
    """
    check_range("dt", dt, 0.0, float("inf"), "s", low_inclusive=False)
    n, m = B.shape
    M = np.zeros((n + m, n + m))
    M[:n, :n] = A
    M[:n, n:] = B
    E = expm(M * dt)
    return E[:n, :n], E[:n, n:]


def discretize_noise(A: np.ndarray, Qc: np.ndarray, dt: float) -> np.ndarray:
    """Van Loan: Qd = ∫₀^dt e^{Aτ} Qc e^{Aᵀτ} dτ, exact, returned symmetrised.

    Args:
        A: (n, n) continuous state matrix.
        Qc: (n, n) continuous white-noise spectral density.
        dt: sample period, s (> 0).
    """
    check_range("dt", dt, 0.0, float("inf"), "s", low_inclusive=False)
    n = A.shape[0]
    M = np.zeros((2 * n, 2 * n))
    M[:n, :n] = -A
    M[:n, n:] = Qc
    M[n:, n:] = A.T
    E = expm(M * dt)
    F = E[n:, n:].T
    Qd = F @ E[:n, n:]
    return 0.5 * (Qd + Qd.T)


def discretize_wheel(inertia_kgm2: float, damping_nms: float, dt: float
                     ) -> tuple[float, float, float, float]:
    """Exact ZOH discretisation of a wheel axis 1/(J s + B) with its angle, as plain floats.

    Continuous: J ω̇ = −B ω + τ, θ̇ = ω. Discrete (:func:`discretize`):
    ω[k] = a ω[k−1] + gω τ[k−1] and θ[k] = θ[k−1] + c ω[k−1] + gθ τ[k−1]; the angle does not
    feed back (F₀₁ = 0) and integrates (F₁₁ = 1), both exactly, so the two products are left
    out of the recursion (checked here).

    Args:
        inertia_kgm2: J, kg·m² (> 0).
        damping_nms: B, N·m·s/rad (≥ 0).
        dt: period, s.

    Returns:
        (a, c, gω, gθ): F₀₀ (dimensionless), F₁₀ (s), G₀ (rad/s per N·m), G₁ (rad per N·m).

    Raises:
        ValueError: if the discretisation does not have F₀₁ = 0 and F₁₁ = 1 exactly.
    """
    F, G = discretize(np.array([[-damping_nms / inertia_kgm2, 0.0], [1.0, 0.0]]),
                      np.array([[1.0 / inertia_kgm2], [0.0]]), dt)
    if F[0, 1] != 0.0 or F[1, 1] != 1.0:
        raise ValueError(f"wheel discretisation: F = {F.tolist()}, expected F01 = 0, F11 = 1")
    return float(F[0, 0]), float(F[1, 0]), float(G[0, 0]), float(G[1, 0])
