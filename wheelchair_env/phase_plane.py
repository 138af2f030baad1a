"""The pitch phase plane of SPEC §4 (pure math, shared by the env's truth and controllers).

Each function takes scalars or arrays (broadcast together, e.g. (N,) for a batch of chairs).
"""

from __future__ import annotations

import numpy as np

REGIONS: tuple[str, str, str] = ("A", "B", "C")
_NAMES = np.array(REGIONS)


def region_code(phi_rad, pitch_rate_rad_s, k_rad_s) -> np.ndarray:
    """Index into :data:`REGIONS` of (φ, ωp) on the phase plane, SPEC §4, elementwise.

    C (2, dangerous) above the stable separatrix ω = −k·φ; below it, A (0, proper safety)
    when ωp < 0, else B (1, semi-safety).

    Args:
        phi_rad: φ = θp − θtip, rad (negative in normal stance); a number or an array.
        pitch_rate_rad_s: ωp, rad/s, + nose-up; a number or an array.
        k_rad_s: separatrix slope k, 1/s (> 0); a number or an array.

    Returns:
        An integer array (0-d for numbers).
    """
    return np.where(pitch_rate_rad_s > -k_rad_s * phi_rad, 2,
                    np.where(pitch_rate_rad_s < 0.0, 0, 1))


def classify_region(phi_rad, pitch_rate_rad_s, k_rad_s):
    """Region of (φ, ωp) on the phase plane, SPEC §4 (see :func:`region_code`): elementwise
    over arrays.

    Returns:
        ``"A"``, ``"B"`` or ``"C"`` for numbers; an array of them (dtype ``<U1``) otherwise.
    """
    region = _NAMES[region_code(phi_rad, pitch_rate_rad_s, k_rad_s)]
    return str(region) if region.ndim == 0 else region


def separatrix_margin(phi_rad, pitch_rate_rad_s, k_rad_s):
    """Signed distance below the separatrix in rate units, rad/s: −k·φ − ωp (< 0 in region C).

    Scalars give a float, arrays an array of the broadcast shape.
    """
    return -k_rad_s * phi_rad - pitch_rate_rad_s
