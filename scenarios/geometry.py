"""Simple shapes of the compiled MuJoCo model for a 3-D view (no rendering, no rerun import).

Visual geoms of the chair (group 2) and the terrain geoms of the world body become
:class:`Shape` records: box, capsule, cylinder, sphere or ellipsoid, with their pose in the
parent body's frame. An infinite MuJoCo plane becomes a thin box of :data:`PLANE_HALF_SIZE_M`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

_TYPES = {0: "plane", 2: "sphere", 3: "capsule", 4: "ellipsoid", 5: "cylinder", 6: "box"}
VISUAL_GROUP = 2
"""MJCF group of the visual geoms (see models/wheelchair/README.md: visual = group 2)."""
PLANE_HALF_SIZE_M = (30.0, 5.0, 0.005)
"""Half sizes of the box drawn for an infinite plane, m: the 20 s runs stay within ±30 m."""


@dataclass(frozen=True)
class Shape:
    """One geom as a simple shape.

    Attributes:
        body: parent body name (``"world"`` for terrain).
        name: geom name.
        kind: ``"box"``, ``"capsule"``, ``"cylinder"``, ``"sphere"`` or ``"ellipsoid"``.
        size: MuJoCo ``geom_size`` meaning per kind: box/ellipsoid half sizes (3,), m; capsule
            and cylinder (radius, half-length along z), m; sphere (radius,), m.
        pos: position in the body frame, m (3,).
        quat: orientation in the body frame, quaternion (w, x, y, z).
        rgba: colour, 0-1 (4,).
    """

    body: str
    name: str
    kind: str
    size: tuple[float, ...]
    pos: tuple[float, float, float]
    quat: tuple[float, float, float, float]
    rgba: tuple[float, float, float, float]


def model_shapes(model) -> list[Shape]:
    """The chair's visual geoms and the terrain geoms of ``model`` (an ``mujoco.MjModel``)."""
    shapes = []
    for g in range(model.ngeom):
        body = int(model.geom_bodyid[g])
        if body != 0 and int(model.geom_group[g]) != VISUAL_GROUP:
            continue
        kind = _TYPES.get(int(model.geom_type[g]))
        if kind is None:
            continue
        size = np.asarray(model.geom_size[g], dtype=float)
        if kind == "plane":
            kind, size = "box", np.array(PLANE_HALF_SIZE_M)
        n = {"box": 3, "ellipsoid": 3, "capsule": 2, "cylinder": 2, "sphere": 1}[kind]
        rgba = model.geom_rgba[g]
        if body == 0 and rgba[3] == 0.0:
            rgba = np.array([0.6, 0.6, 0.6, 1.0])
        shapes.append(Shape(model.body(body).name or "world", model.geom(g).name or f"geom{g}",
                            kind, tuple(float(x) for x in size[:n]),
                            tuple(float(x) for x in model.geom_pos[g]),
                            tuple(float(x) for x in model.geom_quat[g]),
                            tuple(float(x) for x in rgba)))
    return shapes
