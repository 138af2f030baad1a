"""Terrain: the path the chair drives along — segments, presets, MuJoCo geoms, ground truth.

This module is the import point; the parts live in ``terrain_segments`` (segment dataclasses),
``terrain_profile`` (cheap geometry queries) and ``terrain_build`` (``MjSpec`` geoms).

World frame: x forward along the path, y left, z up. The chair's rear axle starts at x = 0,
where the surface height is 0. Signs: ramp angle + uphill in +x; step height + up; cross slope
+ right side (−y) lower. Ramp lengths are along the slope; see ``terrain_segments``.

Example:
    >>> t = Terrain((Flat(1.0), Ramp.from_grade(1, 12, 6.0), Flat(math.inf)), name="landing")
    >>> round(t.height(7.0), 3)  # 1 m flat, then 6 m along a 1:12 ramp, then level
    0.498
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from wheelchair_core.errors import ConfigError, check_choice, check_range
from wheelchair_env.terrain_build import add_terrain
from wheelchair_env.terrain_profile import INFINITE_EXTENT_M, Piece, TerrainProfile
from wheelchair_env.terrain_segments import (
    MAX_CROSS_SLOPE_RAD,
    MAX_RAMP_ANGLE_RAD,
    MAX_STEP_HEIGHT_M,
    CrossSlope,
    Flat,
    Ramp,
    Segment,
    Step,
    grade_angle,
)

__all__ = [
    "INFINITE_EXTENT_M",
    "MAX_CROSS_SLOPE_RAD",
    "MAX_RAMP_ANGLE_RAD",
    "MAX_STEP_HEIGHT_M",
    "PRESETS",
    "CrossSlope",
    "Flat",
    "Piece",
    "Ramp",
    "Segment",
    "Step",
    "Terrain",
    "TerrainProfile",
    "add_terrain",
    "grade_angle",
    "make_terrain",
    "preset",
]


@dataclass(frozen=True)
class Terrain:
    """A path composed of segments, with its ground-contact friction.

    Attributes:
        segments: the path from x = 0 on (a list is converted to a tuple). Rules: see
            :func:`wheelchair_env.terrain_segments.check_sequence`.
        friction: tangential (sliding) friction coefficient, (0.05, 2.0]. Default 1.0: rubber
            on dry concrete is 0.8-1.0 (standard tyre/road tables) and 1 is MuJoCo's default.
        name: label for logs, e.g. the preset name.
        behind_m: length, m, by which the first segment extends behind x = 0, (0, 50], default
            10.0: room for the chair to roll back between pushes or after a failed curb climb
            (a chair rolling back at 1 m/s for 10 s stays on the ground). Ignored for a single
            infinite segment, which extends forever both ways.
    """

    segments: tuple[Segment, ...]
    friction: float = 1.0
    name: str = "custom"
    behind_m: float = 10.0
    _profile: TerrainProfile = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not isinstance(self.segments, tuple | list):
            raise ConfigError("Terrain.segments", self.segments, "a tuple of segments")
        object.__setattr__(self, "segments", tuple(self.segments))
        check_range("Terrain.friction", self.friction, 0.05, 2.0, low_inclusive=False)
        check_range("Terrain.behind_m", self.behind_m, 0.0, 50.0, "m", low_inclusive=False)
        object.__setattr__(self, "_profile", TerrainProfile(self.segments, self.behind_m))

    @property
    def profile(self) -> TerrainProfile:
        """Compiled geometry (pieces, steps, x range)."""
        return self._profile

    def height(self, x: float) -> float:
        """Surface height on the centre line at path coordinate ``x``, m; NaN off the terrain."""
        return self._profile.height(x)

    def slope(self, x: float) -> float:
        """Pitch of the surface at ``x``, rad, + uphill in +x; NaN off the terrain."""
        return self._profile.slope(x)

    def cross_slope(self, x: float) -> float:
        """Lateral tilt of the surface at ``x``, rad, + right side lower; NaN off the terrain."""
        return self._profile.cross_slope(x)

    def distance_along(self, x: float) -> float:
        """Distance along the surface from x = 0 to ``x``, m (− behind); steps add nothing."""
        return self._profile.distance_along(x)

    def segment_at(self, x: float) -> int | None:
        """Index of the segment under ``x`` (right-continuous at steps), None off the terrain."""
        return self._profile.segment_at(x)

    def surface_frame(self, x: float) -> tuple[np.ndarray, np.ndarray]:
        """Surface point (3,) at ``(x, 0)`` and its axes (3×3, columns forward/left/normal).

        See :meth:`TerrainProfile.surface_frame`.
        """
        return self._profile.surface_frame(x)


# ---------------------------------------------------------------------------------- presets

ADA_MAX_RAMP_RAD = grade_angle(1, 12)
"""1:12, the steepest ramp allowed by ADA 405.2 / ISO 21542, rad (≈ 4.76°)."""

ADA_MAX_CROSS_SLOPE_RAD = grade_angle(1, 48)
"""1:48, the steepest cross slope allowed by ADA 403.3, rad (≈ 1.19°)."""


def _angle(name: str, params: dict[str, Any], default_rad: float, key: str = "angle") -> float:
    deg, rad = params.pop(f"{key}_deg", None), params.pop(f"{key}_rad", None)
    if deg is not None and rad is not None:
        raise ConfigError(f"preset({name!r}).{key}_deg", deg, f"either {key}_deg or {key}_rad")
    if deg is not None:
        return math.radians(float(deg))
    return default_rad if rad is None else float(rad)


def _flat(p: dict[str, Any]) -> tuple[Segment, ...]:
    return (Flat(math.inf),)


def _ramp(p: dict[str, Any]) -> tuple[Segment, ...]:
    return (Ramp(_angle("ramp", p, ADA_MAX_RAMP_RAD), math.inf),)


def _step(p: dict[str, Any]) -> tuple[Segment, ...]:
    return (Flat(p.pop("approach_m", 1.0)), Step(p.pop("height_m", 0.05)), Flat(math.inf))


def _cross_slope(p: dict[str, Any]) -> tuple[Segment, ...]:
    return (CrossSlope(_angle("cross_slope", p, ADA_MAX_CROSS_SLOPE_RAD), math.inf),)


def _landing(p: dict[str, Any]) -> tuple[Segment, ...]:
    ramp = Ramp(_angle("landing", p, ADA_MAX_RAMP_RAD), p.pop("ramp_length_m", 6.0))
    return (Flat(p.pop("approach_m", 1.5)), ramp, Flat(math.inf))


def _course(p: dict[str, Any]) -> tuple[Segment, ...]:
    return (
        Flat(2.0),
        Ramp(_angle("course", p, math.radians(6.0), key="ramp_angle"), 3.0),
        Flat(2.0),
        Step(p.pop("step_height_m", -0.05)),
        Flat(1.5),
        CrossSlope(_angle("course", p, math.radians(2.0), key="cross_angle"), 3.0),
        Flat(math.inf),
    )


_PRESETS = {
    "flat": (_flat, ()),
    "ramp": (_ramp, ("angle_deg", "angle_rad")),
    "step": (_step, ("height_m", "approach_m")),
    "cross_slope": (_cross_slope, ("angle_deg", "angle_rad")),
    "landing": (_landing, ("angle_deg", "angle_rad", "ramp_length_m", "approach_m")),
    "course": (_course, ("ramp_angle_deg", "ramp_angle_rad", "cross_angle_deg",
                         "cross_angle_rad", "step_height_m")),
}

PRESETS: tuple[str, ...] = tuple(_PRESETS)
"""Names accepted by :func:`preset`."""

_COMMON = ("friction", "behind_m")


def preset(name: str, **params: Any) -> Terrain:
    """A named terrain.

    Presets (every one also takes ``friction`` and ``behind_m``, see :class:`Terrain`):
        * ``flat``: infinite level ground.
        * ``ramp``: infinite slope starting under the chair (it starts ON the slope); default
          1:12 uphill; ``angle_deg`` or ``angle_rad``, − for downhill.
        * ``step``: ``approach_m`` (1.0) m flat, a ``height_m`` (0.05 m, − down) curb, flat.
        * ``cross_slope``: infinite cross slope, default 1:48; ``angle_deg``/``angle_rad``,
          + right side lower.
        * ``landing``: ``approach_m`` (1.5) m flat → ramp (1:12, ``ramp_length_m`` 6 m along the
          slope, i.e. a 0.50 m rise, within ADA's 0.76 m per run) → level landing.
        * ``course``: flat 2 m → 6° ramp up 3 m → landing 2 m → 5 cm step down → flat 1.5 m →
          2° cross slope 3 m → flat; ``ramp_angle_*``, ``cross_angle_*``, ``step_height_m``.

    Raises:
        ConfigError: unknown preset or parameter (naming it and listing what is allowed), or a
            parameter out of range.
    """
    check_choice("terrain", name, PRESETS)
    build, allowed = _PRESETS[name]
    unknown = sorted(set(params) - set(allowed) - set(_COMMON))
    if unknown:
        raise ConfigError(f"preset({name!r}).{unknown[0]}", params[unknown[0]],
                          "one of " + ", ".join(allowed + _COMMON))
    p = dict(params)
    common = {k: p.pop(k) for k in _COMMON if k in p}
    return Terrain(build(p), name=name, **common)


def make_terrain(spec: str | Terrain | None, **params: Any) -> Terrain:
    """A terrain from a preset name, a :class:`Terrain` (returned as is) or None (``flat``).

    Raises:
        ConfigError: unknown preset/parameter, params given with a Terrain, or a wrong type.
    """
    if spec is None:
        spec = "flat"
    if isinstance(spec, Terrain):
        if params:
            raise ConfigError("make_terrain.params", params, "none when a Terrain is given")
        return spec
    if isinstance(spec, str):
        return preset(spec, **params)
    raise ConfigError("terrain", spec, "a preset name (" + ", ".join(PRESETS) + "), a Terrain "
                      "or None")
