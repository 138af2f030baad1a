"""Build a :class:`~wheelchair_env.terrain.Terrain` into a ``mujoco.MjSpec`` (no XML strings).

Geometry:
    * One infinite segment (the ``flat``, ``ramp`` and ``cross_slope`` presets) → ONE tilted
      plane through the origin: analytic plane contacts, the cheapest there are (cylinder
      wheels on a box step ≈ 1.5× slower than on a plane, measured).
    * Otherwise one box per surface piece: its TOP face is the piece's surface, it is
      ``2 · HALF_WIDTH_M`` wide in y and ``THICKNESS_M`` thick (along its normal), so every box
      goes well below its neighbours. A ramp is a box rotated about y, a cross slope one rotated
      about x. Neighbouring top faces meet edge to edge; a ramp box's end faces are
      perpendicular to the slope and therefore lie under the neighbouring surface, never above
      it (tests check no box pokes above the profile). A step is no geom: it is the vertical
      start/end face of the higher of its two (level) neighbours. An infinite last segment is a
      box ``INFINITE_EXTENT_M`` long (a plane would cut through earlier, lower pieces).

Contacts (see :data:`TORSIONAL_FRICTION`, :data:`ROLLING_FRICTION`): ``contype = conaffinity
= 1`` so the chair's default-collision geoms touch the ground, ``condim = 3`` (tangential
friction only; a wheel that asks for condim 4/6 raises it, MuJoCo takes the max of the two
geoms), friction ``(Terrain.friction, 0.005, 0.0001)``. Terrain geoms have
``priority = GROUND_PRIORITY``, above every chair geom, so MuJoCo uses the *ground's* contact
parameters for every chair-ground pair (without priority it would take the element-wise max of
the two geoms, and a dry-tyre friction of 1.0 would hide a wet or icy ground).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import mujoco
import numpy as np

from wheelchair_env.terrain_profile import Piece, rotation

if TYPE_CHECKING:
    from wheelchair_env.terrain import Terrain

HALF_WIDTH_M = 4.0
"""Half width of terrain boxes in y, m: a chair (≈ 0.65 m wide) can drift 3.5 m sideways."""

THICKNESS_M = 1.0
"""Box thickness below its surface, m: ≫ the tallest step (0.15 m), so faces are covered."""

TORSIONAL_FRICTION = 0.005
"""Torsional friction, m: MuJoCo's default; only used by condim ≥ 4 pairs."""

ROLLING_FRICTION = 0.0001
"""Rolling friction, m: MuJoCo's default, i.e. a rolling-resistance coefficient of 3e-4 for a
0.3 m wheel — deliberately far below real tyres (0.005-0.02) so that, under MuJoCo's max rule,
the chair's own wheel/joint parameters set rolling resistance. Only used by condim 6 pairs."""

CONDIM = 3
"""Contact dimensionality of terrain geoms: normal + 2 tangential (rolling needs no more)."""

_RGBA = {
    "flat": (0.55, 0.55, 0.55, 1.0),
    "ramp": (0.75, 0.62, 0.45, 1.0),
    "cross_slope": (0.45, 0.58, 0.72, 1.0),
}


def _add_materials(spec: mujoco.MjSpec) -> None:
    tex = spec.add_texture()
    tex.name = "terrain_checker"
    tex.type = mujoco.mjtTexture.mjTEXTURE_2D
    tex.builtin = mujoco.mjtBuiltin.mjBUILTIN_CHECKER
    tex.width = tex.height = 64
    tex.rgb1 = (0.9, 0.9, 0.9)
    tex.rgb2 = (0.7, 0.7, 0.7)
    for kind, rgba in _RGBA.items():
        mat = spec.add_material()
        mat.name = f"terrain_{kind}_material"
        mat.rgba = rgba
        mat.texrepeat = (1.0, 1.0)  # one check per metre with texuniform
        mat.texuniform = True
        textures = list(mat.textures)
        textures[int(mujoco.mjtTextureRole.mjTEXROLE_RGB)] = tex.name
        mat.textures = textures


def _quat(rot: np.ndarray) -> np.ndarray:
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, rot.reshape(-1))
    return quat


GROUND_PRIORITY = 2
"""Contact priority of terrain geoms: higher than the chair's, so the ground decides friction."""


def _set_contact(geom: mujoco.MjsGeom, friction: float) -> None:
    geom.priority = GROUND_PRIORITY
    geom.contype = 1
    geom.conaffinity = 1
    geom.condim = CONDIM
    geom.friction = (friction, TORSIONAL_FRICTION, ROLLING_FRICTION)


def _add_box(spec: mujoco.MjSpec, piece: Piece, friction: float) -> None:
    xa, xb = piece.x0, piece.x1
    rot = rotation(piece.slope, piece.cross)
    half_len = 0.5 * (xb - xa) / np.cos(piece.slope)
    top_centre = np.array([0.5 * (xa + xb), 0.0, 0.5 * (piece.height(xa) + piece.height(xb))])
    geom = spec.worldbody.add_geom()
    geom.name = f"terrain_{piece.index}_{piece.kind}"
    geom.type = mujoco.mjtGeom.mjGEOM_BOX
    geom.size = (half_len, HALF_WIDTH_M, 0.5 * THICKNESS_M)
    geom.pos = top_centre - rot[:, 2] * 0.5 * THICKNESS_M
    geom.quat = _quat(rot)
    geom.material = f"terrain_{piece.kind}_material"
    _set_contact(geom, friction)


def add_terrain(spec: mujoco.MjSpec, terrain: Terrain) -> None:
    """Add the terrain's geoms (named ``terrain_<segment index>_<kind>``) to ``spec.worldbody``.

    Also adds a checker texture ``terrain_checker`` and materials ``terrain_<kind>_material``.
    Call once per spec (names would clash). Adds no light, camera or bodies.

    Args:
        spec: the scene being built; modified in place.
        terrain: what to build; its surface passes through (0, 0, 0).
    """
    _add_materials(spec)
    profile = terrain.profile
    if profile.single_plane:
        piece = profile.pieces[0]
        geom = spec.worldbody.add_geom()
        geom.name = f"terrain_0_{piece.kind}"
        geom.type = mujoco.mjtGeom.mjGEOM_PLANE
        geom.size = (0.0, 0.0, 0.05)  # 0, 0: infinite; 0.05 m rendering grid
        geom.pos = (0.0, 0.0, 0.0)
        geom.quat = _quat(rotation(piece.slope, piece.cross))
        geom.material = f"terrain_{piece.kind}_material"
        _set_contact(geom, terrain.friction)
        return
    for piece in profile.pieces:
        _add_box(spec, piece, terrain.friction)
