"""Tests of wheelchair_env.terrain: segment validation, presets, profile geometry, MuJoCo build."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from wheelchair_core.errors import ConfigError
from wheelchair_env.terrain import (
    PRESETS,
    CrossSlope,
    Flat,
    Ramp,
    Step,
    Terrain,
    add_terrain,
    make_terrain,
    preset,
)

G = 9.81
"""Gravity used in the test scenes, m/s² (set explicitly so the closed forms match)."""

EXTRA = {"ramp_down": lambda: preset("ramp", angle_deg=-6.0),
         "box_ramp_down": lambda: Terrain((Flat(1.0), Ramp(math.radians(-6.0), 20.0),
                                           Flat(math.inf)))}


def _scene(terrain: Terrain) -> mujoco.MjSpec:
    spec = mujoco.MjSpec()
    spec.option.gravity = (0.0, 0.0, -G)
    add_terrain(spec, terrain)
    return spec


def _add_free(spec: mujoco.MjSpec, name: str, geom_type: mujoco.mjtGeom, size: tuple,
              pos: np.ndarray, rot: np.ndarray) -> None:
    body = spec.worldbody.add_body()
    body.name = name
    body.pos = pos
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, rot.reshape(-1))
    body.quat = quat
    body.add_freejoint()
    geom = body.add_geom()
    geom.type = geom_type
    geom.size = size


def _sample_xs(terrain: Terrain) -> list[float]:
    """x = 0, the middle of every finite piece, 1 m into a long one, ±1.5 m on a plane."""
    xs = {0.0}
    for p in terrain.profile.pieces:
        if not math.isfinite(p.x0):
            xs.update((-1.5, 1.5))
        elif p.x1 - p.x0 > 100.0:
            xs.add(p.x0 + 1.0)
        else:
            xs.add(0.5 * (p.x0 + p.x1))
    return sorted(xs)


# ------------------------------------------------------------------------------ validation

@pytest.mark.parametrize(
    ("make", "field"),
    [
        (lambda: Flat(0.0), "Flat.length_m"),
        (lambda: Flat(-1.0), "Flat.length_m"),
        (lambda: Ramp(0.4, 1.0), "Ramp.angle_rad"),
        (lambda: Ramp(math.nan, 1.0), "Ramp.angle_rad"),
        (lambda: Ramp(0.1, 0.0), "Ramp.length_m"),
        (lambda: Step(0.2), "Step.height_m"),
        (lambda: Step(0.0), "Step.height_m"),
        (lambda: CrossSlope(0.2, 1.0), "CrossSlope.angle_rad"),
        (lambda: Terrain(()), "Terrain.segments"),
        (lambda: Terrain((Flat(math.inf), Flat(1.0))), r"Terrain.segments\[0\].length_m"),
        (lambda: Terrain((Step(0.05), Flat(1.0))), r"Terrain.segments\[0\]"),
        (lambda: Terrain((Flat(1.0), Step(0.05))), r"Terrain.segments\[1\]"),
        (lambda: Terrain((Flat(1.0), Step(0.05), Ramp(0.1, 1.0))), r"Terrain.segments\[1\]"),
        (lambda: Terrain((Flat(1.0), Step(0.05), Step(0.05), Flat(1.0))),
         r"Terrain.segments\[1\]"),
        (lambda: Terrain(("flat",)), r"Terrain.segments\[0\]"),
        (lambda: Terrain((Flat(1.0),), friction=0.05), "Terrain.friction"),
        (lambda: Terrain((Flat(1.0),), friction=2.5), "Terrain.friction"),
        (lambda: Terrain((Flat(1.0),), behind_m=0.0), "Terrain.behind_m"),
        (lambda: preset("stairs"), "terrain"),
        (lambda: preset("ramp", slope_deg=3.0), r"preset\('ramp'\).slope_deg"),
        (lambda: preset("ramp", angle_deg=3.0, angle_rad=0.05), r"preset\('ramp'\).angle_deg"),
        (lambda: preset("ramp", angle_deg=30.0), "Ramp.angle_rad"),
        (lambda: make_terrain(3.0), "terrain"),
        (lambda: make_terrain(preset("flat"), friction=0.5), "make_terrain.params"),
    ],
)
def test_bad_input_raises_config_error_naming_the_field(make, field):
    """Asserts that every invalid segment, terrain or preset raises ConfigError naming its field."""
    with pytest.raises(ConfigError, match=field):
        make()


def test_unknown_preset_and_param_errors_list_the_allowed_names():
    """Asserts that unknown-name errors list what is allowed, so a typo is easy to fix."""
    with pytest.raises(ConfigError, match="'course'") as err:
        preset("stairs")
    assert all(name in str(err.value) for name in PRESETS)
    with pytest.raises(ConfigError, match="angle_deg, angle_rad, friction"):
        preset("ramp", grade=0.1)


def test_make_terrain_accepts_none_names_and_terrains():
    """Asserts that None gives flat, a name gives that preset and a Terrain is returned as is."""
    assert make_terrain(None) == preset("flat")
    assert make_terrain("step", height_m=0.1).segments[1] == Step(0.1)
    t = Terrain((Flat(2.0), Flat(math.inf)), friction=0.8)
    assert make_terrain(t) is t


def test_ramp_from_grade_gives_atan_of_rise_over_run():
    """Asserts that 1:12 is atan(1/12) ≈ 4.76° and a negative rise is downhill."""
    assert Ramp.from_grade(1, 12, 1.0).angle_rad == pytest.approx(math.radians(4.7636), abs=1e-5)
    assert Ramp.from_grade(-1, 12, 1.0).angle_rad < 0


# -------------------------------------------------------------------------------- geometry

def test_composed_sequence_matches_closed_form():
    """Asserts height/slope/distance of flat 1 m → 10° ramp 2 m (along the slope) → flat."""
    g = math.radians(10.0)
    t = Terrain((Flat(1.0), Ramp(g, 2.0), Flat(math.inf)))
    x_top = 1.0 + 2.0 * math.cos(g)
    assert t.height(x_top) == pytest.approx(2.0 * math.sin(g), abs=1e-12)
    assert t.height(1.0 + 0.5) == pytest.approx(0.5 * math.tan(g), abs=1e-12)
    assert t.distance_along(x_top) == pytest.approx(3.0, abs=1e-12)
    assert t.distance_along(x_top + 4.0) == pytest.approx(7.0, abs=1e-12)
    assert t.slope(1.5) == pytest.approx(g) and t.slope(0.5) == 0.0 and t.slope(x_top + 1) == 0.0
    assert t.height(-1.5) == 0.0 and t.distance_along(-1.5) == -1.5
    assert [t.segment_at(x) for x in (-1.0, 1.2, x_top + 1)] == [0, 1, 2]


def test_first_segment_extends_behind_the_start_with_its_own_geometry():
    """Asserts that behind x = 0 a first ramp keeps sloping (behind_m), and beyond that is NaN."""
    g = 0.1
    t = Terrain((Ramp(g, 3.0), Flat(math.inf)), behind_m=2.0)
    assert t.height(0.0) == 0.0
    assert t.height(-1.0) == pytest.approx(-math.tan(g))
    assert t.distance_along(-1.0) == pytest.approx(-1.0 / math.cos(g))
    assert math.isnan(t.height(-2.5)) and t.segment_at(-2.5) is None
    plane = preset("ramp", angle_rad=g)
    assert plane.height(-100.0) == pytest.approx(-100.0 * math.tan(g))


@pytest.mark.parametrize("name", PRESETS)
def test_height_is_continuous_except_at_steps_where_it_jumps_by_the_step(name):
    """Asserts that at every junction the height jump is 0, or the step height at a step."""
    t = preset(name)
    steps = dict(t.profile.steps)
    for p in t.profile.pieces[1:]:
        jump = t.height(p.x0) - t.height(p.x0 - 1e-9)
        assert jump == pytest.approx(steps.get(p.x0, 0.0), abs=1e-6)
    assert t.height(0.0) == 0.0


def test_surface_frame_signs_follow_the_conventions():
    """Asserts that uphill tilts the forward axis up and + cross slope lifts the left axis."""
    _, r = preset("ramp", angle_deg=5.0).surface_frame(1.0)
    assert r[2, 0] == pytest.approx(math.sin(math.radians(5.0)))
    _, r = preset("cross_slope", angle_deg=5.0).surface_frame(1.0)
    assert r[2, 1] == pytest.approx(math.sin(math.radians(5.0)))  # left side up
    assert r[1, 2] < 0  # normal leans to the right (−y), the low side
    assert np.allclose(r @ r.T, np.eye(3))


# ----------------------------------------------------------------------------------- build

@pytest.mark.parametrize("name", PRESETS)
def test_every_preset_compiles_with_named_colliding_terrain_geoms(name):
    """Asserts that each preset compiles and every geom is a named, colliding terrain geom."""
    t = preset(name)
    model = _scene(t).compile()
    names = [model.geom(i).name for i in range(model.ngeom)]
    assert all(n.startswith("terrain_") for n in names)
    assert len(names) == len(t.profile.pieces)
    assert np.all(model.geom_contype == 1) and np.all(model.geom_conaffinity == 1)
    assert np.allclose(model.geom_friction[:, 0], t.friction)
    if t.profile.single_plane:
        assert model.geom_type[0] == mujoco.mjtGeom.mjGEOM_PLANE


def _inside_any_box(model: mujoco.MjModel, data: mujoco.MjData, point: np.ndarray) -> bool:
    for i in range(model.ngeom):
        local = data.geom_xmat[i].reshape(3, 3).T @ (point - data.geom_xpos[i])
        if np.all(np.abs(local) < model.geom_size[i]):
            return True
    return False


@pytest.mark.parametrize("name", ["step", "landing", "course", "box_ramp_down"])
def test_boxes_are_solid_up_to_the_profile_and_nothing_pokes_above_it(name):
    """Asserts that along y = 0, 1 mm below the profile is inside a box and 1 mm above is not."""
    t = EXTRA[name]() if name in EXTRA else preset(name)
    model = _scene(t).compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    x_end = t.profile.pieces[-1].x0 + 2.0
    for x in np.arange(t.profile.x_range[0] + 0.003, x_end, 0.01):
        z = t.height(x)
        assert _inside_any_box(model, data, np.array([x, 0.0, z - 1e-3])), x
        assert not _inside_any_box(model, data, np.array([x, 0.0, z + 1e-3])), x


def test_step_box_top_is_at_the_curb_height():
    """Asserts that the box after a 0.08 m step has its top face at z = 0.08 m."""
    model = _scene(preset("step", height_m=0.08)).compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "terrain_2_flat")
    assert data.geom_xpos[i, 2] + model.geom_size[i, 2] == pytest.approx(0.08, abs=1e-9)
    assert data.geom_xpos[i, 0] - model.geom_size[i, 0] == pytest.approx(1.0, abs=1e-9)


@pytest.mark.parametrize("name", [*PRESETS, "ramp_down"])
def test_box_placed_by_surface_frame_rests_at_the_predicted_height(name):
    """Asserts that free boxes set on the surface at several x settle where height() says."""
    t = EXTRA[name]() if name in EXTRA else preset(name)
    spec = _scene(t)
    half = np.array([0.1, 0.1, 0.05])
    xs = _sample_xs(t)
    for k, x in enumerate(xs):
        point, rot = t.surface_frame(x)
        _add_free(spec, f"probe_{k}", mujoco.mjtGeom.mjGEOM_BOX, tuple(half),
                  point + rot[:, 2] * (half[2] + 0.002), rot)
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_step(model, data, nstep=int(0.5 / model.opt.timestep))
    for k, x in enumerate(xs):
        pos = data.body(f"probe_{k}").xpos
        point, rot = t.surface_frame(x)
        # 2 mm: soft-contact penetration of a 4 kg box plus creep on the slope (measured ≤ 0.6 mm).
        assert pos == pytest.approx(point + rot[:, 2] * half[2], abs=2e-3), (name, x)


@pytest.mark.parametrize(("name", "x_start"), [("ramp", 0.0), ("ramp_down", 0.0),
                                               ("box_ramp_down", 3.0)])
def test_free_cylinder_rolls_down_a_ramp_at_two_thirds_g_sin_gamma(name, x_start):
    """Asserts that a uniform cylinder (I = m r²/2) rolls along a 6° ramp at (2/3) g sin γ ±1%."""
    t = {"ramp": lambda: preset("ramp", angle_deg=6.0)}.get(name, EXTRA.get(name))()
    spec = _scene(t)
    r = 0.3
    point, rot = t.surface_frame(x_start)
    axis_along_y = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
    _add_free(spec, "wheel", mujoco.mjtGeom.mjGEOM_CYLINDER, (r, 0.05, 0.0),
              point + rot[:, 2] * r, rot @ axis_along_y)
    model = spec.compile()
    data = mujoco.MjData(model)
    forward = rot[:, 0]
    ts, ss = [], []
    p0 = data.qpos[:3].copy()
    for _ in range(int(1.2 / model.opt.timestep)):
        mujoco.mj_step(model, data)
        if data.time >= 0.2:  # skip the contact settling transient
            ts.append(data.time)
            ss.append(forward @ (data.qpos[:3] - p0))
    accel = 2.0 * np.polyfit(ts, ss, 2)[0]
    gamma = t.slope(x_start)
    # 1 %: soft contacts let the rolling constraint comply slightly; Euler discretisation
    # (measured error ≈ 0.02 %).
    assert accel == pytest.approx(-(2.0 / 3.0) * G * math.sin(gamma), rel=0.01)
    assert t.slope(data.qpos[0]) == pytest.approx(gamma)  # stayed on the same ramp
