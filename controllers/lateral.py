"""Lateral (cross-slope) compensation (SPEC §6; proposed in the paper's IV-F, never validated).

On a cross slope with the downhill side to the right, lateral gravity on the body (CoM ahead of
the rear axle) yaws the chair downhill (right): the left wheel is driven forward and the right one
back, so the per-wheel disturbances differ, dΔ = (dL − dR)/2 > 0. The compensator feeds the
difference back as a differential torque,

    τ_L += −Kl · d̂Δ,    τ_R += +Kl · d̂Δ,

i.e. more forward torque on the downhill wheel. Kl = 1 cancels the estimated steady difference.
Stability: the observer models each wheel with Jf/2; if the true differential inertia J_Δ
(wheels + yaw) differs, d̂Δ contains (Jf/2 − J_Δ) ω̇Δ and the loop's effective inertia is
J_Δ + Kl (Jf/2 − J_Δ), positive for any 0 ≤ Kl ≤ 1.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from wheelchair_env.errors import check_range


@dataclass(frozen=True)
class LateralParams:
    """Attributes:
        gain: Kl, dimensionless (N·m of differential torque per N·m of estimated disturbance
            difference). Default 1.0: full cancellation of the estimated steady difference; the
            range 0 to 1 keeps the differential loop's effective inertia positive (module doc).
    """

    gain: float = 1.0

    def __post_init__(self) -> None:
        check_range("gain", self.gain, 0.0, 1.0)


class LateralCompensator:
    """Differential torque from the per-wheel disturbance estimates (module docstring)."""

    name = "lateral"

    def __init__(self, params: LateralParams | None = None) -> None:
        self.params = params if params is not None else LateralParams()

    def reset(self, chair, dt: float) -> None:
        """Nothing depends on the chair or the period."""

    def torque(self, estimate) -> tuple[float, float]:
        """(left, right) torques, N·m, + forward."""
        dd = estimate.d_diff
        if not math.isfinite(dd):
            return 0.0, 0.0
        u = self.params.gain * dd
        return -u, u
