"""Menagerie-style checks of the MJCF model."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from models import WHEELCHAIR_DIR, scene_path, wheelchair_path
from wheelchair_core.errors import ConfigError
from wheelchair_env import names
from wheelchair_env.chair_config import ChairConfig, RiderConfig
from wheelchair_env.chair_model import build_chair_spec, check_standing
from wheelchair_env.physics import ChairPhysics
from wheelchair_env.terrain import PRESETS, make_terrain


def test_model_folder_has_the_menagerie_files():
    """Asserts that the model folder holds the model, scene, README, LICENSE and CHANGELOG."""
    for name in ("wheelchair.xml", "scene.xml", "README.md", "LICENSE", "CHANGELOG.md"):
        assert (WHEELCHAIR_DIR / name).is_file(), name


def test_model_uses_radians_and_has_a_home_keyframe():
    """Asserts that the MJCF states angle="radian" and defines keyframe home."""
    text = wheelchair_path().read_text()
    assert 'angle="radian"' in text
    model = mujoco.MjModel.from_xml_path(str(scene_path()))
    assert model.key(names.HOME_KEY).id == 0


def _all_names() -> list[tuple[mujoco.mjtObj, str]]:
    obj = mujoco.mjtObj
    pairs = [(obj.mjOBJ_BODY, n) for n in (names.FRAME_BODY, names.RIDER_BODY,
                                            *names.DRIVE_WHEEL_BODIES, *names.CASTER_FORK_BODIES,
                                            *names.CASTER_WHEEL_BODIES)]
    pairs += [(obj.mjOBJ_JOINT, n) for n in (names.ROOT_JOINT, *names.DRIVE_WHEEL_JOINTS,
                                             *names.CASTER_SWIVEL_JOINTS,
                                             *names.CASTER_WHEEL_JOINTS)]
    pairs += [(obj.mjOBJ_GEOM, n) for n in (*names.DRIVE_WHEEL_GEOMS, *names.CASTER_WHEEL_GEOMS,
                                            *names.BODY_COLLISION_GEOMS,
                                            *names.DRIVE_WHEEL_VISUAL_GEOMS,
                                            *names.CASTER_WHEEL_VISUAL_GEOMS)]
    pairs += [(obj.mjOBJ_ACTUATOR, n) for n in (*names.HUB_MOTORS, *names.PUSHRIMS)]
    pairs += [(obj.mjOBJ_EQUALITY, n) for n in names.PARKING_BRAKES]
    pairs += [(obj.mjOBJ_SENSOR, n) for n in (names.GYRO_SENSOR, names.ACCELEROMETER_SENSOR,
                                              *names.ENCODER_SENSORS, *names.WHEEL_SPEED_SENSORS,
                                              names.FRAME_ORIENTATION_SENSOR,
                                              *names.FRAME_AXIS_SENSORS,
                                              names.FRAME_POSITION_SENSOR,
                                              names.FRAME_VELOCITY_SENSOR,
                                              *names.CASTER_CONTACT_SENSORS,
                                              *names.FALL_CONTACT_SENSORS)]
    pairs += [(obj.mjOBJ_SITE, names.IMU_SITE), (obj.mjOBJ_CAMERA, names.TRACKING_CAMERA)]
    return pairs


@pytest.mark.parametrize(("kind", "name"), _all_names())
def test_every_name_the_code_uses_exists_in_the_model(kind, name):
    """Asserts that each name in wheelchair_env.names is an element of the compiled model."""
    model = mujoco.MjModel.from_xml_path(str(scene_path()))
    assert mujoco.mj_name2id(model, kind, name) >= 0


def test_every_element_of_the_model_is_named():
    """Asserts that every body, joint, geom, actuator, sensor and site has a name."""
    model = build_chair_spec(ChairConfig(anti_tip=True)).compile()
    obj = mujoco.mjtObj
    for kind, count in ((obj.mjOBJ_BODY, model.nbody), (obj.mjOBJ_JOINT, model.njnt),
                        (obj.mjOBJ_GEOM, model.ngeom), (obj.mjOBJ_ACTUATOR, model.nu),
                        (obj.mjOBJ_SENSOR, model.nsensor), (obj.mjOBJ_SITE, model.nsite)):
        start = 1 if kind == obj.mjOBJ_BODY else 0  # the world body
        for i in range(start, count):
            assert mujoco.mj_id2name(model, kind, i), f"unnamed {kind.name} {i}"


@pytest.mark.parametrize("preset", PRESETS)
@pytest.mark.parametrize("anti_tip", [False, True])
def test_every_scene_steps_one_second_under_random_controls_without_warnings(preset, anti_tip):
    """Asserts that each terrain scene steps 1 s under controls over ctrlrange, warning-free."""
    physics = ChairPhysics(ChairConfig(anti_tip=anti_tip), make_terrain(preset), 0.001)
    physics.place_at_start()
    model, data = physics.model, physics.data
    rng = np.random.default_rng(0)
    lo, hi = model.actuator_ctrlrange.T
    hi = hi.copy()
    lo = lo.copy()
    hi[2:], lo[2:] = 30.0, -30.0  # push rims: a human's range, not the actuator's full scale
    for _ in range(100):
        data.ctrl[:] = rng.uniform(lo, hi)
        mujoco.mj_step(model, data, nstep=10)
    assert not data.warning.number.any(), data.warning.number
    assert np.all(np.isfinite(data.qpos))


def test_variants_change_the_compiled_model():
    """Asserts that rider, wheel, axle and motor variants reach the compiled model."""
    cfg = ChairConfig(rider=RiderConfig(mass_kg=90.0), wheel_radius_m=0.3,
                      peak_motor_torque_nm=55.0, anti_tip=True)
    model = build_chair_spec(cfg).compile()
    assert model.body(names.RIDER_BODY).mass[0] == pytest.approx(90.0)
    assert model.geom(names.DRIVE_WHEEL_GEOMS[0]).size[0] == pytest.approx(0.3)
    assert model.actuator(names.HUB_MOTORS[0]).gear[0] == pytest.approx(55.0)
    assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, names.ANTI_TIP_GEOMS[0]) >= 0
    default = build_chair_spec(ChairConfig()).compile()
    assert mujoco.mj_name2id(default, mujoco.mjtObj.mjOBJ_GEOM, names.ANTI_TIP_GEOMS[0]) == -1


def test_rider_com_behind_the_axle_raises_error_naming_the_field():
    """Asserts that a rider CoM that tips the chair at rest is refused with the field's name."""
    cfg = ChairConfig(rider=RiderConfig(com_forward_m=-0.1))
    with pytest.raises(ConfigError, match=r"rider\.com_forward_m"):
        check_standing(build_chair_spec(cfg).compile(), cfg)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [({"wheel_radius_m": 0.5}, "wheel_radius_m"), ({"peak_motor_torque_nm": 0.0}, "peak_motor"),
     ({"wheel_damping_nms": -1.0}, "wheel_damping")],
)
def test_chair_config_rejects_out_of_range_values(kwargs, field):
    """Asserts that a ChairConfig field out of range raises ConfigError naming it."""
    with pytest.raises(ConfigError, match=field):
        ChairConfig(**kwargs)


def test_rider_config_rejects_negative_mass():
    """Asserts that a negative rider mass raises ConfigError naming rider.mass_kg and the range."""
    with pytest.raises(ConfigError, match=r"rider\.mass_kg = -3.0 .*allowed"):
        RiderConfig(mass_kg=-3.0)


def test_the_footrest_keeps_its_ground_clearance_for_any_wheel_radius():
    """Asserts the footrest's height above level ground, parked, is the same (1 mm: the
    settled tyre and caster sink) for the smallest, reference and largest wheel radius, and
    that a small-wheel chair does not count as fallen when crossing the course (its footrest
    used to clear the ground by 8 mm at R = 0.20 m and touch at the foot of the ramp)."""
    from wheelchair_env.chair_config import ChairConfig
    from wheelchair_env.env import WheelchairEnv

    heights = []
    for r in (0.20, 0.305, 0.36):
        env = WheelchairEnv(chair=ChairConfig(wheel_radius_m=r), sensors="ideal", push="none")
        env.reset(seed=0)
        heights.append(float(env.data.geom_xpos[env.model.geom("footrest_collision").id][2]))
    assert max(heights) - min(heights) < 1e-3
    env = WheelchairEnv(terrain="course", chair=ChairConfig(wheel_radius_m=0.2),
                        sensors="ideal", push="none")
    env.reset(seed=0, options={"initial_speed_m_s": 1.2})
    for _ in range(2500):
        _, _, terminated, _, _ = env.step(np.array([0.12, 0.12]))
        assert not terminated
