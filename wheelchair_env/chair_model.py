"""Build the chair + rider as a ``mujoco.MjSpec`` from the MJCF files and a :class:`ChairConfig`.

The MJCF defaults are the reference chair; a variant edits the spec (never XML text): rider mass,
CoM and inertia, wheel radius, mass and inertia, axle position, motor limit, wheel drag, and the
optional rear anti-tip bars.
"""

from __future__ import annotations

import mujoco
import numpy as np

from models import scene_path
from wheelchair_core.errors import ConfigError
from wheelchair_env import names
from wheelchair_env.chair_config import ChairConfig

REFERENCE_WHEEL_RADIUS_M = 0.305
"""Wheel radius the MJCF is drawn for, m; other radii move the casters (to keep the frame level)
and the footrest (to keep its ground clearance)."""

ANTI_TIP_WHEEL_RADIUS_M = 0.03
"""Radius of the small anti-tip roller, m (typical 50-70 mm roller)."""

ANTI_TIP_BEHIND_AXLE_M = 0.30
"""Anti-tip roller behind the rear axle, m (ISO 7176-1 practice: 0.25-0.35 m)."""

ANTI_TIP_HALF_SPAN_M = 0.20
"""Lateral half distance between the two anti-tip rollers, m."""

MIN_COM_AHEAD_OF_AXLE_M = 0.01
"""The body CoM must be at least this far ahead of the axle, m, or the chair tips at rest."""

MIN_COM_BEHIND_CASTERS_M = 0.05
"""The body CoM must be at least this far behind the caster contacts, m, or it tips forward."""


def _find(spec_list, name: str, kind: str):
    for element in spec_list:
        if element.name == name:
            return element
    raise KeyError(f"{kind} {name!r} not in the chair model")


def build_chair_spec(config: ChairConfig) -> mujoco.MjSpec:
    """Load the scene (chair on a flat floor) and apply the variant in ``config``.

    Returns an uncompiled spec; the caller adds terrain and compiles. The geom named ``floor``
    is still present: the env deletes it when it adds its own terrain.
    """
    spec = mujoco.MjSpec.from_file(str(scene_path()))
    r = config.wheel_radius_m
    dr = r - REFERENCE_WHEEL_RADIUS_M
    dx = -config.axle_forward_m  # frame contents move backward when the axle moves forward

    frame = spec.body(names.FRAME_BODY)
    frame.pos = [0.0, 0.0, r]
    frame.ipos = [frame.ipos[0] + dx, frame.ipos[1], frame.ipos[2]]
    for geom in frame.geoms:
        fromto = np.array(geom.fromto, dtype=float)
        if np.all(np.isfinite(fromto)):
            fromto[[0, 3]] += dx
            geom.fromto = fromto
        else:
            geom.pos = [geom.pos[0] + dx, geom.pos[1], geom.pos[2]]
    for camera in frame.cameras:
        camera.pos = [camera.pos[0] + dx, camera.pos[1], camera.pos[2]]
    # The footrest keeps its ground clearance (as the casters keep the frame level): with
    # smaller wheels the frame sits lower, and a footrest fixed to it would scrape the ground
    # (0.8 cm clearance at R = 0.20 m) and count as a fall.
    for name in names.FOOTREST_GEOMS:
        geom = _find(frame.geoms, name, "geom")
        fromto = np.array(geom.fromto, dtype=float)
        if np.all(np.isfinite(fromto)):
            fromto[[2, 5]] -= dr
            geom.fromto = fromto
        else:
            geom.pos = [geom.pos[0], geom.pos[1], geom.pos[2] - dr]

    rider_cfg = config.rider
    rider = spec.body(names.RIDER_BODY)
    rider.pos = [rider_cfg.com_forward_m + dx, 0.0, rider_cfg.com_height_m]
    rider.mass = rider_cfg.mass_kg
    rider.inertia = [rider_cfg.roll_inertia_kgm2, rider_cfg.pitch_inertia_kgm2,
                     rider_cfg.yaw_inertia_kgm2]
    rider.explicitinertial = True

    for fork_name in names.CASTER_FORK_BODIES:
        fork = spec.body(fork_name)
        fork.pos = [fork.pos[0] + dx, fork.pos[1], fork.pos[2] - dr]

    spin = config.wheel_spin_inertia_kgm2
    for body_name, joint_name in zip(names.DRIVE_WHEEL_BODIES, names.DRIVE_WHEEL_JOINTS,
                                     strict=True):
        wheel = spec.body(body_name)
        wheel.mass = config.wheel_mass_kg
        # Transverse inertia of a rim-dominated wheel is about half the spin inertia.
        wheel.inertia = [0.5 * spin + 0.005, spin, 0.5 * spin + 0.005]
        wheel.explicitinertial = True
        for geom in wheel.geoms:
            if geom.type == mujoco.mjtGeom.mjGEOM_CYLINDER:
                geom.size = [r, geom.size[1], 0.0]
            elif geom.type == mujoco.mjtGeom.mjGEOM_BOX:
                geom.size = [r - 0.025, geom.size[1], geom.size[2]]
        joint = _find(spec.joints, joint_name, "joint")
        joint.damping = [config.wheel_damping_nms, 0.0, 0.0]  # linear term only

    for motor_name in names.HUB_MOTORS:
        motor = _find(spec.actuators, motor_name, "actuator")
        gear = np.zeros(6)
        gear[0] = config.peak_motor_torque_nm
        motor.gear = gear

    if config.anti_tip:
        z = -r + ANTI_TIP_WHEEL_RADIUS_M + config.anti_tip_clearance_m
        for geom_name, side in zip(names.ANTI_TIP_GEOMS, (1.0, -1.0), strict=True):
            frame.add_geom(
                name=geom_name,
                default=spec.find_default("wheelchair"),
                type=mujoco.mjtGeom.mjGEOM_SPHERE,
                size=[ANTI_TIP_WHEEL_RADIUS_M, 0.0, 0.0],
                pos=[-ANTI_TIP_BEHIND_AXLE_M + dx, side * ANTI_TIP_HALF_SPAN_M, z],
                group=3,
                density=0.0,
                rgba=[0.9, 0.6, 0.1, 1.0],
            )

    key = spec.key(names.HOME_KEY)
    qpos = np.array(key.qpos, dtype=float)
    qpos[2] = r
    key.qpos = qpos
    return spec


def check_standing(model: mujoco.MjModel, config: ChairConfig) -> None:
    """Raise :class:`ConfigError` if the compiled chair cannot stand on level ground at rest.

    The body CoM must lie between the rear axle and the caster contacts (with margins).
    """
    from wheelchair_env.summarize import body_com_and_mass, caster_base

    (x, _z), _m = body_com_and_mass(model)
    base = caster_base(model)
    if x < MIN_COM_AHEAD_OF_AXLE_M:
        raise ConfigError(
            "rider.com_forward_m",
            config.rider.com_forward_m,
            f"a value putting the body CoM at least {MIN_COM_AHEAD_OF_AXLE_M} m ahead of the "
            f"rear axle (it is {x:.3f} m), or the chair tips backward at rest",
        )
    if x > base - MIN_COM_BEHIND_CASTERS_M:
        raise ConfigError(
            "rider.com_forward_m",
            config.rider.com_forward_m,
            f"a value putting the body CoM ({x:.3f} m ahead of the axle) at least "
            f"{MIN_COM_BEHIND_CASTERS_M} m behind the casters ({base:.3f} m ahead)",
        )
