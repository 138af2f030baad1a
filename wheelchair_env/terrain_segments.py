"""Terrain segments: the pieces a path is composed of. Pure Python, no MuJoCo.

World frame: x forward along the path, y left, z up. Each segment starts where the previous one
ends; the first starts at x = 0 (the chair's rear axle at the start).

Geometry decisions:
    * ``Ramp.length_m`` is measured **along the slope** (the distance the chair drives), so a
      ramp rises ``length_m · sin(angle)`` over a horizontal run of ``length_m · cos(angle)``.
    * ``CrossSlope.length_m`` is horizontal (= along the surface: a cross slope has no pitch).
    * ``Step`` has zero length: a vertical face at the junction of its neighbours.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from wheelchair_core.errors import ConfigError, check_range

MAX_RAMP_ANGLE_RAD = 0.35
"""Steepest ramp, rad (≈ 20°). Far beyond ADA's 1:12 (4.8°); above it a loaded manual chair
tips backwards at rest and the chair model is not validated there."""

MAX_STEP_HEIGHT_M = 0.15
"""Highest curb, m. Typical kerbs are 0.10-0.15 m; a rear wheel (R ≈ 0.3 m) cannot climb much
more, and taller faces would need more box thickness than the builder guarantees."""

MAX_CROSS_SLOPE_RAD = 0.175
"""Steepest cross slope, rad (≈ 10°); sidewalk cross slopes are ≤ 1:48 (1.19°) by ADA 403.3,
driveway aprons reach 5-8°; beyond 10° the lateral step at a cross-slope junction
(``|y| · tan(angle)``) becomes a curb in itself."""


def grade_angle(rise: float, run: float) -> float:
    """Angle of a grade given as rise over run, rad (+ when ``rise`` > 0).

    Args:
        rise: vertical rise, any length unit, + up.
        run: horizontal run, same unit, > 0.

    Returns:
        ``atan2(rise, run)``, e.g. 1:12 → 0.0831 rad (4.76°).
    """
    check_range("grade.run", run, 0.0, math.inf, low_inclusive=False)
    return math.atan2(float(rise), float(run))


def _check_length(field: str, value: float) -> None:
    check_range(field, value, 0.0, math.inf, "m", low_inclusive=False)


@dataclass(frozen=True, slots=True)
class Flat:
    """Level ground.

    Attributes:
        length_m: horizontal length, m, > 0; ``math.inf`` only as the last segment.
    """

    length_m: float

    def __post_init__(self) -> None:
        _check_length("Flat.length_m", self.length_m)


@dataclass(frozen=True, slots=True)
class Ramp:
    """A constant-grade slope along the path.

    Attributes:
        angle_rad: pitch of the surface, rad, + uphill in +x, − downhill;
            ``|angle_rad| <= MAX_RAMP_ANGLE_RAD``.
        length_m: length **along the slope**, m, > 0; ``math.inf`` only as the last segment.
    """

    angle_rad: float
    length_m: float

    def __post_init__(self) -> None:
        check_range("Ramp.angle_rad", self.angle_rad, -MAX_RAMP_ANGLE_RAD, MAX_RAMP_ANGLE_RAD,
                    "rad")
        _check_length("Ramp.length_m", self.length_m)

    @classmethod
    def from_grade(cls, rise: float, run: float, length_m: float) -> Ramp:
        """Ramp from a grade, e.g. ``Ramp.from_grade(1, 12, 6.0)`` (1:12, 6 m along the slope).

        Args:
            rise: vertical rise, + uphill, − downhill (any unit, same as ``run``).
            run: horizontal run, > 0.
            length_m: length along the slope, m.
        """
        return cls(grade_angle(rise, run), length_m)


@dataclass(frozen=True, slots=True)
class Step:
    """A curb: a vertical face of zero length between two neighbouring segments.

    Attributes:
        height_m: height change, m, + up, − down; ``0 < |height_m| <= MAX_STEP_HEIGHT_M``.
    """

    height_m: float

    def __post_init__(self) -> None:
        check_range("Step.height_m", self.height_m, -MAX_STEP_HEIGHT_M, MAX_STEP_HEIGHT_M, "m")
        if self.height_m == 0:
            raise ConfigError("Step.height_m", self.height_m,
                              f"nonzero, [-{MAX_STEP_HEIGHT_M}, {MAX_STEP_HEIGHT_M}] m")


@dataclass(frozen=True, slots=True)
class CrossSlope:
    """Ground tilted sideways (about the path's x axis), level along the path.

    The centre line (y = 0) keeps the height of the preceding surface; the surface height at
    lateral offset y is ``z + y · tan(angle_rad)``. At each end of a cross slope the left and
    right sides therefore meet the neighbouring level ground with a small step of
    ``|y| · tan(angle_rad)`` (1 cm at y = 0.3 m and 2°): boxes cannot warp.

    Attributes:
        angle_rad: lateral tilt, rad, **+ means the ground falls toward −y (right side lower)**,
            i.e. a right-handed rotation about +x; ``|angle_rad| <= MAX_CROSS_SLOPE_RAD``.
        length_m: horizontal length, m, > 0; ``math.inf`` only as the last segment.
    """

    angle_rad: float
    length_m: float

    def __post_init__(self) -> None:
        check_range("CrossSlope.angle_rad", self.angle_rad, -MAX_CROSS_SLOPE_RAD,
                    MAX_CROSS_SLOPE_RAD, "rad")
        _check_length("CrossSlope.length_m", self.length_m)


Segment = Flat | Ramp | Step | CrossSlope
"""Any terrain segment."""

SEGMENT_TYPES: tuple[type, ...] = (Flat, Ramp, Step, CrossSlope)


def segment_kind(segment: Segment) -> str:
    """Short lower-case name of a segment's kind: ``flat``, ``ramp``, ``step``, ``cross_slope``."""
    return {Flat: "flat", Ramp: "ramp", Step: "step", CrossSlope: "cross_slope"}[type(segment)]


def check_sequence(segments: tuple[Segment, ...]) -> None:
    """Validate the order of segments; raise :class:`ConfigError` naming the offending index.

    Rules: non-empty; every item a segment; ``length_m = inf`` only on the last; a ``Step`` is
    neither first (the chair would start on a curb edge) nor last (nothing to step onto), not
    next to another ``Step`` (merge them) and not next to a ``Ramp`` (a box ramp's end face is
    perpendicular to the slope, so the curb face would lean; put a ``Flat`` in between).
    """
    if len(segments) == 0:
        raise ConfigError("Terrain.segments", segments, "a non-empty tuple of segments")
    n = len(segments)
    for i, seg in enumerate(segments):
        field = f"Terrain.segments[{i}]"
        if not isinstance(seg, SEGMENT_TYPES):
            raise ConfigError(field, seg, "one of Flat, Ramp, Step, CrossSlope")
        if not isinstance(seg, Step) and math.isinf(seg.length_m) and i != n - 1:
            raise ConfigError(f"{field}.length_m", seg.length_m,
                              "finite (> 0 m); math.inf only on the last segment")
        if isinstance(seg, Step):
            if i in (0, n - 1):
                raise ConfigError(field, seg, "a Step neither first nor last")
            for j in (i - 1, i + 1):
                if isinstance(segments[j], Step | Ramp):
                    raise ConfigError(field, seg,
                                      f"a Step between Flat/CrossSlope segments, "
                                      f"not next to {type(segments[j]).__name__} [{j}]")
