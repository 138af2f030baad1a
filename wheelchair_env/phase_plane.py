"""The pitch phase plane of SPEC §4 (pure math, shared by the env's truth and controllers)."""

from __future__ import annotations

import numpy as np

REGIONS: tuple[str, str, str] = ("A", "B", "C")


def classify_region(phi_rad, pitch_rate_rad_s, k_rad_s):
    """Region of (φ, ωp) on the phase plane, SPEC §4: elementwise over arrays.

    C (dangerous) above the stable separatrix ω = −k·φ; below it, A (proper safety) when
    ωp < 0, else B (semi-safety).

    Args:
        phi_rad: φ = θp − θtip, rad (negative in normal stance); a number or an array.
        pitch_rate_rad_s: ωp, rad/s, + nose-up; a number or an array.
        k_rad_s: separatrix slope k, 1/s (> 0); a number or an array.

    Returns:
        ``"A"``, ``"B"`` or ``"C"`` for numbers; an array of them (dtype ``<U1``) otherwise.
    """
    region = np.where(pitch_rate_rad_s > -k_rad_s * phi_rad, "C",
                      np.where(pitch_rate_rad_s < 0.0, "A", "B"))
    return str(region) if region.ndim == 0 else region


def separatrix_margin(phi_rad: float, pitch_rate_rad_s: float, k_rad_s: float) -> float:
    """Signed distance below the separatrix in rate units, rad/s: −k·φ − ωp (< 0 in region C)."""
    return -k_rad_s * phi_rad - pitch_rate_rad_s
