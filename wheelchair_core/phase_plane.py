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
    when ωp < 0, else B (1, semi-safety). A NaN coordinate is not above the separatrix and
    not negative: B.

    Args:
        phi_rad: φ = θp − θtip, rad (negative in normal stance); scalar or array.
        pitch_rate_rad_s: ωp, rad/s, + nose-up; scalar or array.
        k_rad_s: separatrix slope k, 1/s (> 0); scalar or array.

    Returns:
        An integer array of the broadcast shape (0-d for scalars).
    """
    phi = np.asarray(phi_rad, dtype=float)
    rate = np.asarray(pitch_rate_rad_s, dtype=float)
    return np.where(rate > -np.asarray(k_rad_s, dtype=float) * phi, 2,
                    np.where(rate < 0.0, 0, 1))


def classify_region(phi_rad, pitch_rate_rad_s, k_rad_s):
    """Region of (φ, ωp) on the phase plane, SPEC §4 (see :func:`region_code`).

    Returns:
        ``"A"``, ``"B"`` or ``"C"`` (a str) for scalar inputs; else an array of them of the
        broadcast shape (dtype ``<U1``).
    """
    region = _NAMES[region_code(phi_rad, pitch_rate_rad_s, k_rad_s)]
    return str(region) if region.ndim == 0 else region


def separatrix_margin(phi_rad, pitch_rate_rad_s, k_rad_s):
    """Signed distance below the separatrix in rate units, rad/s: −k·φ − ωp (< 0 in region C).

    Scalars give a float, arrays an array of the broadcast shape.
    """
    return -k_rad_s * phi_rad - pitch_rate_rad_s
