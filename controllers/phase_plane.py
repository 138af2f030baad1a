"""The pitch phase plane of SPEC §4 (Fig. 8): balance-point offset, regions, the α law.

Pure functions of floats (no state, no MuJoCo). The regions come from
:mod:`wheelchair_env.phase_plane` (also pure), re-exported here.

Coordinates: φ = θp − θtip (rad; negative in normal stance, 0 at the balance point) and ωp
(rad/s, + nose-up). Linearised about the balance point with τf = 0, φ̈ = k²φ; the stable
separatrix ω = −kφ is the paper's "negative slope asymptote".
"""

from __future__ import annotations

import math

from wheelchair_env.phase_plane import REGIONS, classify_region, separatrix_margin

__all__ = ["REGIONS", "alpha_law", "balance_offset", "classify_region", "region",
           "separatrix_margin"]

#: The region logic exists once, in the env's pure module (no MuJoCo): the controllers' estimate
#: and the env's ground truth are classified by the same function. ``region(φ, ωp, k)`` is
#: :func:`wheelchair_env.phase_plane.classify_region`: C above the separatrix (ωp > −kφ),
#: below it A when ωp < 0, else B.
region = classify_region


def balance_offset(theta_p: float, theta_tip: float) -> float:
    """φ = θp − θtip, rad."""
    return theta_p - theta_tip


def alpha_law(phi: float, omega_p: float, alpha_max: float, beta: float) -> float:
    """Assistance ratio of eq. 9 with SPEC §4's domain decisions, dimensionless.

    α = α_max · exp(β · ωp / φ) for φ < 0 and ωp ≥ 0 (moving toward the balance point);
    α = α_max for φ < 0 and ωp < 0 (ωp/φ > 0: moving away from it, capped);
    α = 0 for φ ≥ 0 (at or past the balance point).

    The result lies in [0, α_max], is continuous in ωp at ωp = 0, non-increasing in ωp for
    φ < 0, and tends to 0 as φ → 0⁻ with ωp > 0.

    Args:
        phi: φ̂ = θ̂p − θtip, rad.
        omega_p: ω̂p, rad/s, + nose-up.
        alpha_max: largest assistance ratio, dimensionless (≥ 0).
        beta: β, s (β·ωp/φ is dimensionless); larger β = earlier cut.
    """
    if not (phi < 0.0 and omega_p - omega_p == 0.0):  # NaN/inf estimates → no assistance
        return 0.0
    if omega_p <= 0.0:
        return alpha_max
    return alpha_max * math.exp(beta * omega_p / phi)
