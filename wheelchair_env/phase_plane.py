"""The pitch phase plane of SPEC §4 (pure math, shared by the env's truth and controllers)."""

from __future__ import annotations

REGIONS: tuple[str, str, str] = ("A", "B", "C")


def classify_region(phi_rad: float, pitch_rate_rad_s: float, k_rad_s: float) -> str:
    """Region of (φ, ωp) on the phase plane, SPEC §4.

    C (dangerous) above the stable separatrix ω = −k·φ; below it, A (proper safety) when
    ωp < 0, else B (semi-safety).

    Args:
        phi_rad: φ = θp − θtip, rad (negative in normal stance).
        pitch_rate_rad_s: ωp, rad/s, + nose-up.
        k_rad_s: separatrix slope k, 1/s (> 0).
    """
    if pitch_rate_rad_s > -k_rad_s * phi_rad:
        return "C"
    return "A" if pitch_rate_rad_s < 0.0 else "B"


def separatrix_margin(phi_rad: float, pitch_rate_rad_s: float, k_rad_s: float) -> float:
    """Signed distance below the separatrix in rate units, rad/s: −k·φ − ωp (< 0 in region C)."""
    return -k_rad_s * phi_rad - pitch_rate_rad_s
