"""Compiled path geometry: cheap ground-truth queries along the centre line (y = 0).

A :class:`TerrainProfile` turns a segment sequence into contiguous *pieces* (one per segment
with length; steps are height jumps between pieces), each with a constant pitch and roll.
Queries are a ``bisect`` and a few float operations: pure Python, no numpy in the hot path.

Conventions:
    * Queries are **right-continuous**: at the x of a step they give the surface after it.
    * The first segment is extended ``behind_m`` behind x = 0 with its own geometry (a ramp keeps
      sloping, a cross slope keeps tilting), so the chair can roll back a little; when the whole
      terrain is one infinite segment, it extends to −inf (it is built as one plane).
    * A last segment with ``length_m = inf`` ends after ``INFINITE_EXTENT_M`` (horizontal) unless
      it is the only segment: that is where the built box ends.
    * Outside the built surface every query returns NaN (the chair has left the terrain).
"""

from __future__ import annotations

import math
from bisect import bisect_right
from dataclasses import dataclass

import numpy as np

from wheelchair_core.errors import ConfigError
from wheelchair_env.terrain_segments import (
    CrossSlope,
    Ramp,
    Segment,
    Step,
    check_sequence,
    segment_kind,
)

INFINITE_EXTENT_M = 500.0
"""Horizontal length, m, given to an infinite last segment of a multi-segment terrain (built as
a box). Reason: a chair at 3 m/s for 60 s covers 180 m; 500 m is ample and keeps boxes sane."""


@dataclass(frozen=True, slots=True)
class Piece:
    """One surface piece with constant pitch and roll.

    Attributes:
        index: index of the segment in ``Terrain.segments``.
        kind: segment kind (``flat``, ``ramp``, ``cross_slope``).
        x0: horizontal start, m (may be −inf for a single infinite segment).
        x1: horizontal end, m (may be +inf for a single infinite segment).
        x_ref: x at which the segment starts (0 for the first), m.
        z_ref: centre-line height at ``x_ref``, m.
        s_ref: distance along the path at ``x_ref``, m.
        slope: pitch, rad, + uphill in +x.
        cross: lateral tilt, rad, + right side (−y) lower.
    """

    index: int
    kind: str
    x0: float
    x1: float
    x_ref: float
    z_ref: float
    s_ref: float
    slope: float
    cross: float

    def height(self, x: float) -> float:
        """Centre-line height at ``x`` on this piece's plane, m."""
        return self.z_ref + (x - self.x_ref) * math.tan(self.slope)

    def distance(self, x: float) -> float:
        """Distance along the surface from x = 0 to ``x`` on this piece's plane, m."""
        return self.s_ref + (x - self.x_ref) / math.cos(self.slope)


class TerrainProfile:
    """Centre-line geometry of a segment sequence.

    Args:
        segments: validated sequence (see :func:`check_sequence`).
        behind_m: length, m, by which the first segment extends behind x = 0.
    """

    __slots__ = ("_x0s", "pieces", "single_plane", "steps")

    def __init__(self, segments: tuple[Segment, ...], behind_m: float) -> None:
        check_sequence(segments)
        self.single_plane: bool = len(segments) == 1 and math.isinf(segments[0].length_m)
        """True when the terrain is one infinite segment, built as one tilted plane."""
        pieces: list[Piece] = []
        steps: list[tuple[float, float]] = []
        x = z = s = 0.0
        for i, seg in enumerate(segments):
            if isinstance(seg, Step):
                z += seg.height_m
                steps.append((x, seg.height_m))
                continue
            slope = seg.angle_rad if isinstance(seg, Ramp) else 0.0
            cross = seg.angle_rad if isinstance(seg, CrossSlope) else 0.0
            if math.isinf(seg.length_m):
                dx = math.inf if self.single_plane else INFINITE_EXTENT_M
            else:
                dx = seg.length_m * math.cos(slope)
            x0 = x
            if i == 0:
                x0 = -math.inf if self.single_plane else -behind_m
            piece = Piece(i, segment_kind(seg), x0, x + dx, x, z, s, slope, cross)
            pieces.append(piece)
            x, z, s = piece.x1, piece.height(piece.x1), piece.distance(piece.x1)
        self.pieces: tuple[Piece, ...] = tuple(pieces)
        """Contiguous surface pieces, ordered in x."""
        self.steps: tuple[tuple[float, float], ...] = tuple(steps)
        """(x of the face, m; height change, m, + up) for each step."""
        self._x0s = [p.x0 for p in pieces]

    @property
    def x_range(self) -> tuple[float, float]:
        """(first, last) x covered by the built surface, m (±inf for a single plane)."""
        return self.pieces[0].x0, self.pieces[-1].x1

    def piece_at(self, x: float) -> Piece | None:
        """The piece under ``x`` (right-continuous), or None outside the built surface."""
        i = bisect_right(self._x0s, x) - 1
        if i < 0 or x > self.pieces[-1].x1 or x != x:  # x != x: NaN
            return None
        return self.pieces[i]

    def segment_at(self, x: float) -> int | None:
        """Index in ``Terrain.segments`` of the segment under ``x``, or None outside."""
        p = self.piece_at(x)
        return None if p is None else p.index

    def height(self, x: float) -> float:
        """Surface height on the centre line (y = 0) at ``x``, m; NaN outside."""
        p = self.piece_at(x)
        return math.nan if p is None else p.height(x)

    def slope(self, x: float) -> float:
        """Pitch of the surface at ``x``, rad, + uphill in +x; NaN outside."""
        p = self.piece_at(x)
        return math.nan if p is None else p.slope

    def cross_slope(self, x: float) -> float:
        """Lateral tilt of the surface at ``x``, rad, + right side (−y) lower; NaN outside."""
        p = self.piece_at(x)
        return math.nan if p is None else p.cross

    def distance_along(self, x: float) -> float:
        """Distance along the surface from x = 0 to ``x``, m, − behind the start; NaN outside.

        Only the treads count: a step's vertical face adds nothing.
        """
        p = self.piece_at(x)
        return math.nan if p is None else p.distance(x)

    def surface_frame(self, x: float) -> tuple[np.ndarray, np.ndarray]:
        """Point and orientation of the local surface at ``(x, 0)``.

        Returns:
            point: ``(x, 0, height(x))``, m, shape (3,).
            rotation: 3×3 matrix whose columns are the surface's forward, left and normal axes in
                the world frame: ``R_y(−slope) · R_x(cross_slope)`` (a positive rotation about y
                tips +x *down* because y points left, hence the minus for + uphill). Placing a
                body with this orientation gives it pitch = slope (+ nose-up) and
                roll = cross_slope (+ left side up).

        Raises:
            ConfigError: if ``x`` is outside the built surface.
        """
        p = self.piece_at(x)
        if p is None:
            raise ConfigError("x", x, f"within the terrain {self.x_range} m")
        return np.array([x, 0.0, p.height(x)]), rotation(p.slope, p.cross)


def rotation(slope: float, cross: float) -> np.ndarray:
    """``R_y(−slope) · R_x(cross)``: surface axes for pitch ``slope`` and roll ``cross``, rad."""
    cp, sp = math.cos(slope), math.sin(slope)
    cr, sr = math.cos(cross), math.sin(cross)
    r_pitch = np.array([[cp, 0.0, -sp], [0.0, 1.0, 0.0], [sp, 0.0, cp]])
    r_roll = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
    return r_pitch @ r_roll
