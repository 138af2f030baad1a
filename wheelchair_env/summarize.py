"""Derive the :class:`ChairSummary` from a compiled MuJoCo model (never from guesses).

Everything is read in the ``home`` pose on level ground (frame level, θp = 0).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from wheelchair_core.chair_summary import ChairSummary
from wheelchair_env import names


def _home_data(model: mujoco.MjModel) -> mujoco.MjData:
    data = mujoco.MjData(model)
    key = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, names.HOME_KEY)
    mujoco.mj_resetDataKeyframe(model, data, key)
    # Place the frame level with its axle at the origin's height: only relative positions matter.
    mujoco.mj_kinematics(model, data)
    mujoco.mj_comPos(model, data)
    return data


def _body_ids(model: mujoco.MjModel) -> tuple[int, list[int], list[int]]:
    """Frame id, ids of the pitching body (frame subtree minus drive wheels), drive wheel ids."""
    frame = model.body(names.FRAME_BODY).id
    wheels = [model.body(n).id for n in names.DRIVE_WHEEL_BODIES]
    body = []
    for b in range(model.nbody):
        a = b
        while a not in (0, frame):
            a = model.body_parentid[a]
        if a == frame and b not in wheels:
            body.append(b)
    return frame, body, wheels


def body_com_and_mass(model: mujoco.MjModel) -> tuple[tuple[float, float], float]:
    """Body (everything but the drive wheels) CoM (forward, up) from the axle, m; and mass, kg."""
    data = _home_data(model)
    frame, body, _ = _body_ids(model)
    axle = data.xpos[frame]
    m = model.body_mass[body]
    com = (m[:, None] * data.xipos[body]).sum(axis=0) / m.sum() - axle
    return (float(com[0]), float(com[2])), float(m.sum())


def caster_base(model: mujoco.MjModel) -> float:
    """Forward distance from the rear axle to the caster wheel axles (contacts when level), m."""
    data = _home_data(model)
    frame = model.body(names.FRAME_BODY).id
    xs = [data.xpos[model.body(n).id][0] for n in names.CASTER_WHEEL_BODIES]
    return float(np.mean(xs) - data.xpos[frame][0])


def summarize(model: mujoco.MjModel) -> ChairSummary:
    """Compute the chair summary (SPEC §3/§4 parameters) from the compiled model."""
    data = _home_data(model)
    frame, body, wheels = _body_ids(model)
    axle = data.xpos[frame].copy()

    m_i = model.body_mass[body]
    m = float(m_i.sum())
    rel = data.xipos[body] - axle
    com = (m_i[:, None] * rel).sum(axis=0) / m
    # Pitch (about world y) inertia of the body about its own CoM: rotated body inertias plus
    # parallel-axis terms in the x-z plane.
    j_pitch = 0.0
    for b, mb, rb in zip(body, m_i, rel, strict=True):
        rot = data.ximat[b].reshape(3, 3)
        inertia_world = rot @ np.diag(model.body_inertia[b]) @ rot.T
        d = rb - com
        j_pitch += inertia_world[1, 1] + mb * (d[0] ** 2 + d[2] ** 2)

    wheel_mass = float(model.body_mass[wheels].sum())
    wheel_spin = 0.0
    for b in wheels:
        rot = data.ximat[b].reshape(3, 3)
        wheel_spin += float((rot @ np.diag(model.body_inertia[b]) @ rot.T)[1, 1])
    radius = float(model.geom(names.DRIVE_WHEEL_GEOMS[0]).size[0])
    damping = float(
        sum(model.dof_damping[model.joint(j).dofadr[0]] for j in names.DRIVE_WHEEL_JOINTS)
    )
    wheel_y = [data.xpos[b][1] for b in wheels]
    track = float(abs(wheel_y[0] - wheel_y[1]))
    peak = float(model.actuator(names.HUB_MOTORS[0]).gear[0])
    gravity = float(-model.opt.gravity[2])
    total = m + wheel_mass
    # Whole-system CoM (wheels sit at the axle): tipping about the rear contact line, braked.
    x_sys = com[0] * m / total
    z_sys = com[2] * m / total
    stability = math.atan2(x_sys, z_sys + radius)
    return ChairSummary(
        wheel_radius_m=radius,
        track_width_m=track,
        wheel_mass_kg=wheel_mass,
        wheel_inertia_kgm2=wheel_spin,
        wheel_damping_nms=damping,
        body_mass_kg=m,
        body_pitch_inertia_kgm2=float(j_pitch),
        pitch_damping_nms=0.0,
        com_forward_m=float(com[0]),
        com_height_m=float(com[2]),
        caster_base_m=caster_base(model),
        peak_motor_torque_nm=peak,
        gravity_m_s2=gravity,
        total_mass_kg=total,
        static_stability_braked_rad=stability,
    )
