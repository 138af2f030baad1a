"""The chair in its scene: compiled model + data, named indices, placement, brakes, truth.

Speaks the domain's language (pitch, wheel speed, casters on the ground) so the env loop never
touches raw MuJoCo indices. Sign conventions: SPEC §2 (θp + nose-up, ωf + rolling forward).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import mujoco
import numpy as np

from wheelchair_core.chair_summary import ChairSummary
from wheelchair_core.errors import ConfigError, check_range
from wheelchair_env import names, rider_update
from wheelchair_env.chair_config import ChairConfig, RiderConfig
from wheelchair_env.chair_model import build_chair_spec, check_standing
from wheelchair_env.summarize import summarize
from wheelchair_env.terrain import Terrain, add_terrain

MAX_PHYSICS_TIMESTEP_S = 0.001
"""Largest physics step, s: the contact time constant (20 ms default solref) needs ≥ 10 steps,
and 1 kHz is the control rate of power-assist units; finer steps are used for faster control."""

SETTLE_TIME_S = 0.3
"""Time the chair is left braked on its start pose at reset so tyres settle into contact, s
(≈ 15 contact time constants)."""


def _sensor_slice(model: mujoco.MjModel, name: str) -> slice:
    sensor = model.sensor(name)
    return slice(int(sensor.adr[0]), int(sensor.adr[0] + sensor.dim[0]))


def frame_angles(axes: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(pitch θp + nose-up, roll + left side up, heading + turning left), rad, of frames whose
    x, y and z axes in world coordinates are the rows of ``axes`` (n, 9): ``x = axes[:, 0:3]``,
    ``y = axes[:, 3:6]``, ``z = axes[:, 6:9]`` (the columns of the rotation matrix R, so
    ``axes[:, 3c + r]`` is R[r, c]; :data:`~wheelchair_env.names.FRAME_AXIS_SENSORS`)."""
    pitch = np.arctan2(axes[:, 2], np.hypot(axes[:, 0], axes[:, 1]))
    return pitch, np.arctan2(axes[:, 5], axes[:, 8]), np.arctan2(axes[:, 1], axes[:, 0])


def all_touching(sensordata: np.ndarray, ids: Sequence[int]) -> np.ndarray:
    """(n,) True where every contact sensor ``ids`` reads a touch in rows of ``sensordata``."""
    return (sensordata[:, ids] > 0.0).all(axis=1)


def any_touching(sensordata: np.ndarray, ids: Sequence[int]) -> np.ndarray:
    """(n,) True where some contact sensor ``ids`` reads a touch in rows of ``sensordata``."""
    return (sensordata[:, ids] > 0.0).any(axis=1)


def _quat_from_matrix(rot: np.ndarray) -> np.ndarray:
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(rot).ravel())
    return quat


class ChairPhysics:
    """Builds the scene from a chair variant and a terrain, and reads it back in SI units.

    Args:
        chair: the chair + rider variant.
        terrain: the path.
        timestep_s: physics time step, s, in (0, 0.001].
    """

    def __init__(self, chair: ChairConfig, terrain: Terrain, timestep_s: float) -> None:
        check_range("timestep_s", timestep_s, 0.0, MAX_PHYSICS_TIMESTEP_S, "s",
                    low_inclusive=False)
        spec = build_chair_spec(chair)
        spec.delete(spec.geom("floor"))
        spec.delete(spec.material("ground"))
        spec.delete(spec.texture("grid"))
        add_terrain(spec, terrain)
        spec.option.timestep = timestep_s
        self.model: mujoco.MjModel = spec.compile()
        check_standing(self.model, chair)
        self.data = mujoco.MjData(self.model)
        self.terrain = terrain
        self.config = chair
        self.summary: ChairSummary = summarize(self.model)
        m = self.model
        self.frame_id = m.body(names.FRAME_BODY).id
        root = m.joint(names.ROOT_JOINT)
        self.root_qpos = int(root.qposadr[0])
        self.root_dof = int(root.dofadr[0])
        self.wheel_qpos = np.array([m.joint(j).qposadr[0] for j in names.DRIVE_WHEEL_JOINTS])
        self.wheel_dof = np.array([m.joint(j).dofadr[0] for j in names.DRIVE_WHEEL_JOINTS])
        self.motor_ids = np.array([m.actuator(a).id for a in names.HUB_MOTORS])
        self.push_ids = np.array([m.actuator(a).id for a in names.PUSHRIMS])
        if not (np.array_equal(self.motor_ids, [0, 1]) and np.array_equal(self.push_ids, [2, 3])):
            raise RuntimeError("actuator order in the MJCF must be hub motors, then push rims")
        self.push_limit_nm = float(m.actuator(names.PUSHRIMS[0]).ctrlrange[1])
        self.brake_ids = np.array([m.equality(e).id for e in names.PARKING_BRAKES])
        self.gyro = _sensor_slice(m, names.GYRO_SENSOR)
        self.accel = _sensor_slice(m, names.ACCELEROMETER_SENSOR)
        enc = [_sensor_slice(m, s) for s in names.ENCODER_SENSORS]
        self.encoder = slice(enc[0].start, enc[1].stop)
        spd = [_sensor_slice(m, s) for s in names.WHEEL_SPEED_SENSORS]
        self.wheel_speed = slice(spd[0].start, spd[1].stop)
        self.caster_contact = [_sensor_slice(m, s).start for s in names.CASTER_CONTACT_SENSORS]
        axes = [_sensor_slice(m, s) for s in names.FRAME_AXIS_SENSORS]
        if [a.stop - a.start for a in axes] != [3, 3, 3] or not (
                axes[0].stop == axes[1].start and axes[1].stop == axes[2].start):
            raise RuntimeError("the frame axis sensors must be adjacent, x, y, z")
        self.frame_axes = slice(axes[0].start, axes[2].stop)
        self.frame_position = _sensor_slice(m, names.FRAME_POSITION_SENSOR)
        self.frame_velocity = _sensor_slice(m, names.FRAME_VELOCITY_SENSOR)
        self.fall_contact = tuple(_sensor_slice(m, s).start for s in names.FALL_CONTACT_SENSORS)
        if len(self.fall_contact) != 4:
            raise RuntimeError("fallen_part_on_ground expects four fall contact sensors")
        self.home_key = m.key(names.HOME_KEY).id

    # --- state setting ---------------------------------------------------------------------

    def place_at_start(self, x_m: float = 0.0) -> None:
        """Reset to ``home`` and put the chair on the terrain surface, its wheels touching it at
        x_m (the axle is R along the surface normal from there: R·sin γ behind x_m on a slope γ,
        so the env's ``distance_m`` starts near −R·tan γ, −2.5 cm on 1:12, not at 0).

        The frame takes the local surface orientation (pitch = slope, roll = cross slope).
        """
        m, d = self.model, self.data
        mujoco.mj_resetDataKeyframe(m, d, self.home_key)
        point, rot = self.terrain.surface_frame(x_m)
        axle = point + self.summary.wheel_radius_m * rot[:, 2]
        q = self.root_qpos
        d.qpos[q:q + 3] = axle
        d.qpos[q + 3:q + 7] = _quat_from_matrix(rot)
        mujoco.mj_forward(m, d)

    def set_rider(self, rider: RiderConfig) -> ChairSummary:
        """Give the compiled chair a new rider in place (≈ 4 ms; a new env ≈ 8 ms).

        Exactly as a rebuild with that rider would be (see :mod:`wheelchair_env.rider_update`);
        updates :attr:`config` and :attr:`summary` and returns the new summary. The state in
        :attr:`data` is not re-settled: place and settle the chair afterwards.

        Raises:
            ConfigError: the chair cannot stand with this rider; nothing is changed.
        """
        return rider_update.set_rider(self, rider)

    def set_parking_brake(self, on: bool) -> None:
        """Engage (hold each wheel at its current angle relative to the frame) or release.

        Takes effect at the next step: the constraints are rebuilt here (``mj_forward``), as
        the env's split step expects the state it starts from to be forwarded.
        """
        if not isinstance(on, bool | np.bool_):
            raise ConfigError("on", on, "True or False")
        for eq, adr in zip(self.brake_ids, self.wheel_qpos, strict=True):
            self.model.eq_data[eq, 0] = self.data.qpos[adr]
            self.data.eq_active[eq] = 1 if on else 0
        mujoco.mj_forward(self.model, self.data)

    def settle(self, seconds: float = SETTLE_TIME_S, release: bool = True) -> None:
        """Step with brakes on and no torque for ``seconds``, zero the clock, and release the
        brakes (``release=False``: leave them on, the chair parked at rest)."""
        d = self.data
        d.ctrl[:] = 0.0
        self.set_parking_brake(True)
        mujoco.mj_step(self.model, d, nstep=max(1, round(seconds / self.model.opt.timestep)))
        d.time = 0.0
        if release:
            self.set_parking_brake(False)  # forwards the released state
        else:
            mujoco.mj_forward(self.model, d)

    def set_rolling(self, speed_m_s: float, heading_rad: float) -> None:
        """Turn the chair by ``heading_rad`` about the surface normal at the axle (+ left) and
        set it rolling at ``speed_m_s`` along its heading (+ forward), every wheel rolling
        without slip; the rest of the state (pose, clock) is kept. Call after :meth:`settle`.
        """
        m, d = self.model, self.data
        q, v = self.root_qpos, self.root_dof
        _, rot = self.terrain.surface_frame(float(self.axle_position()[0]))
        turn = np.zeros(4)
        mujoco.mju_axisAngle2Quat(turn, rot[:, 2], heading_rad)
        quat = np.zeros(4)
        mujoco.mju_mulQuat(quat, turn, d.qpos[q + 3:q + 7].copy())
        d.qpos[q + 3:q + 7] = quat
        c, s = math.cos(heading_rad), math.sin(heading_rad)
        forward = c * rot[:, 0] + s * rot[:, 1]
        d.qvel[:] = 0.0
        d.qvel[v:v + 3] = speed_m_s * forward  # free joint: linear velocity in world axes
        d.qvel[self.wheel_dof] = speed_m_s / self.summary.wheel_radius_m
        for joint, geom in zip(names.CASTER_WHEEL_JOINTS, names.CASTER_WHEEL_GEOMS,
                               strict=True):
            d.qvel[m.joint(joint).dofadr[0]] = speed_m_s / float(m.geom(geom).size[0])
        mujoco.mj_forward(m, d)

    # --- truth -----------------------------------------------------------------------------

    def frame_angles(self) -> tuple[float, float, float]:
        """(pitch θp + nose-up, roll + left side up, heading + turning left), rad."""
        pitch, roll, heading = frame_angles(self.data.sensordata[None, self.frame_axes])
        return float(pitch[0]), float(roll[0]), float(heading[0])

    def pitch_rate(self) -> float:
        """ωp, frame pitch rate about its lateral axis, + nose-up, rad/s (= −gyro_y)."""
        return -float(self.data.sensordata[self.gyro.start + 1])

    def axle_position(self) -> np.ndarray:
        """World position of the rear-axle centre, m (a copy: it does not follow the state)."""
        return self.data.xpos[self.frame_id].copy()

    def casters_on_ground(self) -> bool:
        """True when both caster wheels touch something (the ground)."""
        return bool(all_touching(self.data.sensordata[None, :], self.caster_contact)[0])

    def fallen_part_on_ground(self) -> bool:
        """True when a part that only touches the ground in a fall does (handles, head...)."""
        return bool(any_touching(self.data.sensordata[None, :], self.fall_contact)[0])
