"""The pitch phase plane of SPEC §4 (Fig. 8): balance-point offset, regions, the α law.

Pure functions (no state, no MuJoCo) of scalars or arrays (a batch of chairs: shape (N,)).
The regions come from :mod:`wheelchair_core.phase_plane` (also pure), re-exported here.

Coordinates: φ = θp − θtip (rad; negative in normal stance, 0 at the balance point) and ωp
(rad/s, + nose-up). Linearised about the balance point with τf = 0, φ̈ = k²φ; the stable
separatrix ω = −kφ is the paper's "negative slope asymptote".

The assistance law (:class:`controllers.assistance.PhasePlaneRatio`) looks eq. 9 up as
``controllers.phase_plane.alpha_law`` at every call, so replacing that attribute (e.g.
``monkeypatch.setattr("controllers.phase_plane.alpha_law", ...)``) changes the next step.
"""

from __future__ import annotations

import numpy as np

from wheelchair_core.phase_plane import REGIONS, classify_region, separatrix_margin

__all__ = ["REGIONS", "alpha_law", "balance_offset", "classify_region", "region",
           "separatrix_margin"]

#: The region logic exists once, in the env's pure module (no MuJoCo): the controllers' estimate
#: and the env's ground truth are classified by the same function. ``region(φ, ωp, k)`` is
#: :func:`wheelchair_core.phase_plane.classify_region`: C above the separatrix (ωp > −kφ),
#: below it A when ωp < 0, else B.
region = classify_region


def balance_offset(theta_p, theta_tip):
    """φ = θp − θtip, rad (scalars or arrays)."""
    return theta_p - theta_tip


def alpha_law(phi, omega_p, alpha_max, beta):
    """Assistance ratio of eq. 9 with SPEC §4's domain decisions, dimensionless.

    α = α_max · exp(β · ωp / φ) for φ < 0 and ωp > 0 (moving toward the balance point);
    α = α_max for φ < 0 and ωp ≤ 0 (ωp/φ ≥ 0: at rest or moving away from it, capped);
    α = 0 for φ ≥ 0 (at or past the balance point) and for a NaN/inf estimate (no
    assistance without a usable estimate).

    The result lies in [0, α_max], is continuous in ωp at ωp = 0, non-increasing in ωp for
    φ < 0, and tends to 0 as φ → 0⁻ with ωp > 0.

    Args:
        phi: φ̂ = θ̂p − θtip, rad; scalar or array.
        omega_p: ω̂p, rad/s, + nose-up; scalar or array.
        alpha_max: largest assistance ratio, dimensionless (≥ 0).
        beta: β, s (β·ωp/φ is dimensionless); larger β = earlier cut.

    Returns:
        α of the broadcast shape; a numpy float64 scalar for scalar inputs.
    """
    phi = np.asarray(phi, dtype=float)
    omega_p = np.asarray(omega_p, dtype=float)
    normal = (phi < 0.0) & np.isfinite(omega_p)  # NaN φ compares False
    # β ωp/φ moving toward the balance point, ±0 for ωp ≤ 0 (exp(±0) = 1: α = α_max); the
    # denominator is −1 outside normal stance, whose value the last line discards
    exponent = beta * np.maximum(omega_p, 0.0) / np.where(normal, phi, -1.0)
    return np.where(normal, alpha_max * np.exp(exponent), 0.0)[()]
