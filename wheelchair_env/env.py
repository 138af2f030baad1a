"""``WheelchairSlope-v0``: a power-assisted manual wheelchair with rider on slopes and steps."""

from __future__ import annotations

import math
import operator
import struct
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces

from wheelchair_env import names
from wheelchair_env.chair_config import ChairConfig, RiderConfig, make_chair_config, rider_config
from wheelchair_env.chair_summary import ChairSummary
from wheelchair_env.errors import ConfigError, check_number, check_range
from wheelchair_env.physics import MAX_PHYSICS_TIMESTEP_S, ChairPhysics
from wheelchair_env.push import PushModel, make_push
from wheelchair_env.reward import RewardConfig
from wheelchair_env.sensors import SensorConfig, SensorSuite, make_sensor_config
from wheelchair_env.terrain import Terrain, make_terrain
from wheelchair_env.terrain_profile import Piece, rotation

try:  # the compiled outputs of a step (setup.py); without a C compiler, the Python path
    from wheelchair_env._step_kernel import Kernel as _StepKernel
except ImportError:  # pragma: no cover - depends on the install
    _StepKernel = None

TIP_MARGIN_RAD = 0.35
"""The chair counts as tipped once θp exceeds θtip by this much, rad (20°): far inside region C,
where neither rider nor motor can bring the CoM back in front of the axle; the handles or head
touching the ground also count."""

_FLOAT_DTYPES = (np.dtype(np.float64), np.dtype(np.float32))
_atan2 = math.atan2
_hypot = math.hypot
_cos = math.cos
_sqrt = math.sqrt
_mj_step = mujoco.mj_step
_mj_step1 = mujoco.mj_step1
_mj_step2 = mujoco.mj_step2
_frombuffer = np.frombuffer
_bytearray = bytearray
_pack = struct.Struct("16d").pack  # 10 readings + 6 info values, native float64
# Where each array of the observation and info lies in that buffer.
_ENCODER, _GYRO, _ACCEL, _PUSHRIM = slice(0, 2), slice(2, 5), slice(5, 8), slice(8, 10)
_WHEEL_SPEED, _PUSH_TORQUE, _MOTOR_TORQUE = slice(10, 12), slice(12, 14), slice(14, 16)

_WARNINGS = tuple(mujoco.mjtWarning(i).name for i in range(int(mujoco.mjtWarning.mjNWARNING)))


RESET_OPTIONS: tuple[str, ...] = ("initial_speed_m_s", "initial_heading_rad")
"""Keys of ``WheelchairEnv.reset(options=...)``: a rolling start."""

MAX_INITIAL_SPEED_M_S = 3.0
"""Largest rolling-start speed, m/s: above a running pace, beyond any manual chair in use."""


def _truth_ids(ph: ChairPhysics) -> tuple[int, ...]:
    """Indices into sensordata of the true encoder (2), gyro (3) and accelerometer (3)."""
    return (*range(ph.encoder.start, ph.encoder.stop), *range(ph.gyro.start, ph.gyro.stop),
            *range(ph.accel.start, ph.accel.stop))


def reset_options(options: Any, allowed: Sequence[str]) -> dict[str, Any]:
    """``reset``'s ``options`` as a dict whose keys are all in ``allowed``.

    Raises:
        ConfigError: ``options`` is not a mapping or None (``options``), or it has a key not in
            ``allowed`` (``options.<key>``, the first such key in the given order).
    """
    if options is None:
        return {}
    if not isinstance(options, Mapping):
        raise ConfigError("options", options, "a dict of reset options (keys "
                          + ", ".join(allowed) + ") or None")
    opts = dict(options)
    for key in opts:
        if key not in allowed:
            raise ConfigError(f"options.{key}", opts[key], "keys " + ", ".join(allowed))
    return opts


def start_options(options: Mapping[str, Any] | None) -> tuple[float, float]:
    """(speed, m/s; heading, rad) of a rolling start from ``reset``'s options, validated.

    Raises:
        ConfigError: an unknown key, a value that is not a number, or out of range.
    """
    opts = reset_options(options, RESET_OPTIONS)
    speed = check_number("options.initial_speed_m_s", opts.get("initial_speed_m_s", 0.0),
                         -MAX_INITIAL_SPEED_M_S, MAX_INITIAL_SPEED_M_S, "m/s")
    heading = check_number("options.initial_heading_rad", opts.get("initial_heading_rad", 0.0),
                           -math.pi / 2, math.pi / 2, "rad")
    return speed, heading


class WheelchairEnv(gym.Env):
    """A power-assisted manual wheelchair with rider, driven by its hub motors.

    ## Description
    A rear-wheel-drive manual wheelchair (24-inch drive wheels with hub motors, two swivel
    casters with trail) carrying a 75 kg rider drives along a terrain path (flat, ramp, step,
    cross slope, or a course). The rider pushes the hand rims (a push model); the agent or
    controller commands the two hub motors, as in the power-assisted chairs of Oh, Hata and
    Hori (ACC 2005). Both drive torques react on the frame and pitch it nose-up: a hard push,
    multiplied by assistance, lifts the casters and can tip the chair over backwards.

    ## Action Space
    ``Box(-1, 1, (2,), float32)``: hub-motor command of the left and right wheel as a fraction
    of the peak motor torque ``env.unwrapped.chair.peak_motor_torque_nm`` (N·m), + forward.
    Out-of-range values are clipped; the applied torque is ``info["motor_torque_nm"]``.

    | Num | Action                 | Min | Max | XML name         | Unit            |
    |-----|------------------------|-----|-----|------------------|-----------------|
    | 0   | left hub-motor torque  | -1  | 1   | left_hub_motor   | fraction of peak|
    | 1   | right hub-motor torque | -1  | 1   | right_hub_motor  | fraction of peak|

    ## Observation Space
    ``Dict`` of what a real controller measures (noise, bias, quantisation, saturation and
    faults from ``sensors``), never ground truth:

    | Key            | Shape | Meaning                                                 | Unit  |
    |----------------|-------|---------------------------------------------------------|-------|
    | encoder        | (2,)  | wheel angle relative to the frame (= θf + θp), quantised | rad   |
    | gyro           | (3,)  | frame angular velocity in frame axes (x fwd, y left,     | rad/s |
    |                |       | z up); the pitch rate ωp (+ nose-up) is ``-gyro[1]``     |       |
    | accelerometer  | (3,)  | specific force in frame axes ((0, 0, g) level, at rest)  | m/s²  |
    | pushrim_torque | (2,)  | rider's hand-rim torque, left and right, + forward       | N·m   |

    A ``Dropout`` sensor fault makes a reading NaN (outside the space on purpose: "missing").

    ## Rewards
    ``reward = reward_progress + reward_rider_effort + reward_tip`` (see :class:`RewardConfig`):
    metres travelled along the path, minus 0.01 per joule of rider work, minus 100 on tipping.

    ## Starting State
    The chair stands at rest on the terrain at path coordinate 0 (on the slope for ``ramp``),
    settled for 0.3 s with its parking brakes on; the clock reads 0. The observation ``reset``
    returns is of the parked chair (what a unit switched on while parked reads: at rest), and
    the brakes are released after it, so the first step starts free.
    ``reset(options={"initial_speed_m_s": v, "initial_heading_rad": h})`` starts it rolling
    instead (released, turned by h about the surface normal, + left; speed v, + forward).

    ## Episode End
    ``terminated`` when the chair has tipped (θp > θtip + 0.35 rad, or the push handles,
    backrest, footrest or rider's head touch the ground) or on a MuJoCo warning (bad
    qpos/qvel/qacc, contact or constraint buffer full; ``info["physics_error"]`` names it).
    MuJoCo has then reset the simulation to the model's initial pose: the observation and the
    state fields of that step's ``info`` describe that pose, not the failed state, and the step
    credits no progress (``reward_progress`` is 0).
    ``truncated`` when the rear axle leaves the built terrain where it has an edge (more than
    ``behind_m``, 10 m by default, behind the start, or past the end of a finite one; the
    single-plane presets flat, ramp and cross_slope have none): ``info["off_terrain"]`` is then
    True, ``slope_rad`` NaN, and distance and reward stay finite (the end piece's geometry
    extended). Truncation after ``max_episode_steps`` (20 000 steps, 20 s at 1 kHz, for
    ``WheelchairSlope-v0``).

    ## Arguments
    | Parameter      | Type                        | Default     | Description                  |
    |----------------|-----------------------------|-------------|------------------------------|
    | terrain        | str, Terrain                | "flat"      | preset name or a Terrain     |
    | terrain_params | dict                        | None        | preset parameters, e.g.      |
    |                |                             |             | ``{"angle_deg": 6}``         |
    | push           | str, PushModel, callable    | "default"   | "none", "default" (strokes), |
    |                |                             |             | a PushModel, f(t, obs)->(2,) |
    | rider          | RiderConfig, dict           | None        | rider mass, CoM, inertia     |
    | chair          | ChairConfig                 | None        | wheels, axle, motor, anti-tip|
    | sensors        | str, SensorConfig           | "default"   | "ideal" turns noise off      |
    | control_hz     | float                       | 1000        | control rate, Hz [50, 4000]  |
    | reward         | RewardConfig                | None        | reward weights               |
    | render_mode    | str                         | None        | "rgb_array" or "human"       |
    | width, height  | int                         | 640, 480    | rgb_array image size, pixels |

    ## Version History
    * v0: initial version.
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 1000}  # noqa: RUF012
    """Class default for the default 1 kHz control; each env sets ``render_fps`` to its own
    control rate."""

    def __init__(
        self,
        terrain: str | Terrain | None = "flat",
        terrain_params: Mapping[str, Any] | None = None,
        push: str | PushModel | Callable | None = "default",
        rider: RiderConfig | Mapping[str, float] | None = None,
        chair: ChairConfig | None = None,
        sensors: str | SensorConfig | None = "default",
        control_hz: float = 1000.0,
        reward: RewardConfig | None = None,
        render_mode: str | None = None,
        width: int = 640,
        height: int = 480,
    ) -> None:
        check_range("control_hz", control_hz, 50.0, 4000.0, "Hz")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ConfigError("render_mode", render_mode, "None, 'human' or 'rgb_array'")
        check_range("width", width, 16, 4096, "pixels")
        check_range("height", height, 16, 4096, "pixels")
        self.control_hz = float(control_hz)
        self.control_dt = 1.0 / self.control_hz
        # one frame per step: Gymnasium's RecordVideo and HumanRendering play frames at
        # render_fps, so it must be the step rate for real-time playback (as MujocoEnv asserts)
        self.metadata = {**type(self).metadata, "render_fps": round(self.control_hz)}
        self.n_substeps = math.ceil(self.control_dt / MAX_PHYSICS_TIMESTEP_S - 1e-9)
        self._steps = 0  # control steps since reset: the clock is steps × control_dt, exactly
        self._off_terrain = False  # the axle is past either end of the built surface
        self._piece_normal = (0.0, 0.0, 1.0)  # surface normal of the cached piece, world axes
        self.terrain = make_terrain(terrain, **dict(terrain_params or {}))
        self.chair_config = make_chair_config(chair, dict(rider) if isinstance(rider, Mapping)
                                              else rider)
        self.physics = ChairPhysics(self.chair_config, self.terrain,
                                    self.control_dt / self.n_substeps)
        self.chair = self.physics.summary
        self._check_terrain_supported()
        self.model = self.physics.model
        self.data = self.physics.data
        self.sensor_config = make_sensor_config(sensors)
        self.sensors = SensorSuite(self.sensor_config, self.control_dt)
        self.push_model = make_push(push)
        self.reward_config = reward if reward is not None else RewardConfig()
        self.render_mode = render_mode
        self.width, self.height = int(width), int(height)
        self._renderer: Any = None
        self._viewer: Any = None

        lo, hi = self.model.actuator_ctrlrange[self.physics.motor_ids].T
        self.action_space = spaces.Box(lo.astype(np.float32), hi.astype(np.float32),
                                       dtype=np.float32)
        self.observation_space = spaces.Dict(
            {
                key: spaces.Box(low, high, dtype=np.float64)
                for key, (low, high) in self.sensors.bounds().items()
            }
        )
        self._peak = self.chair.peak_motor_torque_nm
        self._theta_tip = self.chair.theta_tip_rad
        self._k = self.chair.k_rad_s
        self._push_limit = self.physics.push_limit_nm
        ph = self.physics
        # Indices into sensordata of what step reads (one tolist() of it per step).
        self._gyro_y = ph.gyro.start + 1
        self._wheel_speed_ids = (ph.wheel_speed.start, ph.wheel_speed.start + 1)
        self._caster_ids = tuple(ph.caster_contact)
        self._fall_ids = ph.fall_contact
        self._truth_ids = _truth_ids(ph)
        # encoder, gyro, accel; push appended
        self._truth_get = operator.itemgetter(*self._truth_ids)
        self._use_kernel = True  # the compiled step kernel where built (step_kernel_in_use)
        self._bind_views()
        self._piece: Piece | None = None  # terrain piece under the axle at the last step
        self._piece_cos = 1.0  # cos(its slope)
        # the kernel's copy of it: x0, x1, s_ref, x_ref, cos, surface normal, slope for info
        self._piece_args: tuple[float, ...] | None = None
        self._obs: dict[str, np.ndarray] = {}
        self._push: tuple[float, float] = (0.0, 0.0)  # rider's hand-rim torque, N·m
        self._action: tuple[float, float] = (0.0, 0.0)  # applied motor command, fraction
        self._distance = 0.0

    def _bind_views(self) -> None:
        """Live views into ``self.data`` read on every step (rebound after unpickling)."""
        d = self.data
        ph = self.physics
        self._warning_numbers = numbers = d.warning.number
        # The whole mjWarningStat array ({int lastinfo; int number} per warning) as 8-byte
        # words: all zero until MuJoCo raises a warning; a memoryview compares in ~0.1 µs.
        last = d.warning.lastinfo
        addr = numbers.__array_interface__["data"][0]
        if (numbers.dtype == np.int32 and last.dtype == np.int32 and numbers.strides == (8,)
                and last.strides == (8,)
                and last.__array_interface__["data"][0] == addr - 4):
            whole = np.lib.stride_tricks.as_strided(last, shape=(2 * len(numbers),),
                                                    strides=(4,))
            self._warning_words: Any = memoryview(whole).cast("B").cast("Q")
            self._no_warning_words: Any = memoryview(bytes(whole.nbytes)).cast("Q")
        else:  # unknown layout: compare a copy of the counters (slower)
            self._warning_words = self._no_warning_words = None
        self._no_warnings = bytes(numbers.nbytes)
        self._ctrl: Any = memoryview(d.ctrl)  # item writes: ~0.3 µs cheaper than numpy's
        self._sensordata = d.sensordata
        self._frame_xmat = d.xmat[ph.frame_id]
        self._frame_xpos = d.xpos[ph.frame_id]
        self._root_vel = d.qvel[ph.root_dof:ph.root_dof + 3]
        self._rebuild_kernel()

    def _rebuild_kernel(self) -> None:
        """Build the step kernel anew on the current views and constants (it copies them),
        or leave it None where the Python path was chosen; called whenever one changes."""
        self._kernel = self._make_kernel() if getattr(self, "_use_kernel", False) else None

    def _make_kernel(self) -> Any:
        """The compiled step kernel on this env's live views and constants, or None where
        it was not built (the Python path then does the same work)."""
        if _StepKernel is None:
            return None
        indices = (*self._truth_ids, self._gyro_y, *self._wheel_speed_ids, *self._caster_ids,
                   *self._fall_ids)
        step, sq, lo, hi = self._sensors.plain_constants()
        rc = self._reward_config
        constants = (self._theta_tip, self._k, self._peak, TIP_MARGIN_RAD, rc.progress_weight,
                     rc.effort_weight, rc.tip_penalty, self.control_dt, step, *sq)
        return _StepKernel(self._sensordata, self._frame_xmat, self._frame_xpos,
                           self._root_vel, indices, constants, lo, hi)

    @property
    def reward_config(self) -> RewardConfig:
        """The reward's weights; replace it with another :class:`RewardConfig` to change
        them (the step kernel's copy follows)."""
        return self._reward_config

    @reward_config.setter
    def reward_config(self, reward: RewardConfig) -> None:
        if not isinstance(reward, RewardConfig):
            raise ConfigError("reward", reward, "a RewardConfig or None")
        self._reward_config = reward
        self._rebuild_kernel()

    @property
    def sensors(self) -> SensorSuite:
        """The sensor model; replace it with another :class:`SensorSuite` (of this control
        period) to change it, then :meth:`reset` (the step kernel's copy follows)."""
        return self._sensors

    @sensors.setter
    def sensors(self, suite: SensorSuite) -> None:
        if not isinstance(suite, SensorSuite):
            raise ConfigError("sensors", suite, "a SensorSuite")
        self._sensors = suite
        self._rebuild_kernel()

    @property
    def step_kernel_in_use(self) -> bool:
        """True when fault-free steps build their outputs in the compiled kernel
        (``wheelchair_env/_step_kernel.c``), False on the Python path. Same numbers either
        way, bit for bit; only the cost differs. Set it False to run the Python path (the
        reference) on this env; True where the kernel was not built raises ``RuntimeError``."""
        return self._kernel is not None

    @step_kernel_in_use.setter
    def step_kernel_in_use(self, on: bool) -> None:
        if on and _StepKernel is None:
            raise RuntimeError("the step kernel was not built (no C compiler at install); "
                               "the Python path is in use")
        self._use_kernel = bool(on)
        self._rebuild_kernel()

    def _warnings_fired(self) -> bool:
        """True when MuJoCo has raised a warning since the last reset of ``data``."""
        if self._warning_words is not None:
            return self._warning_words != self._no_warning_words
        return self._warning_numbers.tobytes() != self._no_warnings

    def _check_terrain_supported(self) -> None:
        """Reject terrain so steep that the chair, parked facing uphill, would tip backwards,
        and a first segment too short to hold the parked chair (drive-wheel contact at x = 0,
        casters ``caster_base_m`` ahead, their wheels a radius further)."""
        caster_r = float(self.physics.model.geom(names.CASTER_WHEEL_GEOMS[0]).size[0])
        footprint = self.chair.caster_base_m + caster_r
        first_end = self.terrain.profile.pieces[0].x1
        if first_end < footprint:
            raise ConfigError(
                "terrain first segment (approach_m of the presets)", f"{first_end:.3f} m",
                f"at least {footprint:.3f} m, this chair's footprint from the drive-wheel "
                "contact to the front of the casters (the chair starts on the first segment)")
        limit = self.chair.static_stability_braked_rad
        steepest = max((abs(p.slope) for p in self.terrain.profile.pieces), default=0.0)
        if steepest >= limit:
            raise ConfigError(
                "terrain slope",
                f"{math.degrees(steepest):.2f}°",
                f"below {math.degrees(limit):.2f}°, this chair's static rear stability "
                "(steeper, the parked chair tips over backwards)",
            )

    # --- Gymnasium API ------------------------------------------------------------------

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Place the chair at the start, settle it braked, observe it, release it; see
        "Starting State".

        Args:
            seed: seeds ``np_random`` (sensor noise, and any randomness of the push model).
            options: a rolling start, ``{"initial_speed_m_s": v, "initial_heading_rad": h}``
                (either may be left out, default 0): the settled chair is turned by ``h``
                about the surface normal (+ left, |h| ≤ π/2) and set rolling at ``v`` m/s
                (+ forward, |v| ≤ 3 m/s), wheels rolling without slip.
        """
        speed, heading = start_options(options)  # first: a refused reset changes nothing
        super().reset(seed=seed)
        self.physics.place_at_start(0.0)
        rolling = speed != 0.0 or heading != 0.0
        # At rest, the first observation is of the parked chair (brakes on, at rest: what the
        # unit reads when it is switched on), and the brakes are released after it, so the
        # first step starts free; a rolling start is released before it is set rolling.
        self.physics.settle(release=rolling)
        if rolling:
            self.physics.set_rolling(speed, heading)
        self.sensors.reset(self.np_random)
        self.push_model.reset(self.np_random)
        self._push = (0.0, 0.0)
        self._action = (0.0, 0.0)
        self._piece = None
        self._piece_cos = 1.0
        self._piece_args = None
        self._steps = 0
        self._off_terrain = False
        x = float(self.physics.axle_position()[0])
        self._distance = self.terrain.distance_along(x)
        truth = self._truth_get(self._sensordata.tolist()) + self._push
        self._obs, info = self._obs_and_info(self.sensors.sample_values(self.data.time, truth))
        if not rolling:
            self.physics.set_parking_brake(False)
        return self._obs, info

    def step(self, action):
        # A float64 or float32 array (the action space's dtype) passes as is: tolist() widens
        # float32 to the same Python floats a float64 copy would give.
        a = (action if type(action) is np.ndarray and action.dtype in _FLOAT_DTYPES
             else np.asarray(action, dtype=np.float64))
        if a.shape != (2,):
            raise ValueError(f"action must have shape (2,), got {a.shape}")
        a0, a1 = a.tolist()
        if not (-1.0 <= a0 <= 1.0 and -1.0 <= a1 <= 1.0):  # out of range, or NaN
            if not (math.isfinite(a0) and math.isfinite(a1)):
                raise ValueError(f"action must be finite, got {[a0, a1]}")
            a0 = 1.0 if a0 > 1.0 else (-1.0 if a0 < -1.0 else a0)
            a1 = 1.0 if a1 > 1.0 else (-1.0 if a1 < -1.0 else a1)
        d = self.data
        t = d.time
        p0, p1 = self.push_model.torques(t, self._obs)
        lim = self._push_limit
        if not (-lim <= p0 <= lim and -lim <= p1 <= lim):  # beyond the rim limit, or NaN
            if not (math.isfinite(p0) and math.isfinite(p1)):
                raise ValueError(f"push model {self.push_model!r} gave torques {[p0, p1]} at "
                                 f"t = {t} s; they must be finite")
            p0 = lim if p0 > lim else (-lim if p0 < -lim else p0)
            p1 = lim if p1 > lim else (-lim if p1 < -lim else p1)
        self._action = (a0, a1)  # the Python path's _outputs reads it; _push it sets itself
        ctrl = self._ctrl
        ctrl[0] = a0
        ctrl[1] = a1
        ctrl[2] = p0
        ctrl[3] = p1
        # mj_step split so that what is read below is the state *after* the step: mj_step2
        # finishes the step begun by the last mj_step1 (acceleration with this ctrl, then the
        # integration), mj_step1 computes positions, velocities and their sensors at the new
        # state. The trajectory is mj_step's, bit for bit; the acceleration-stage reading (the
        # accelerometer) is the one the integrator used over the period that just ended.
        model = self.model
        _mj_step2(model, d)
        if self.n_substeps > 1:
            _mj_step(model, d, self.n_substeps - 1)
        _mj_step1(model, d)
        self._steps = k = self._steps + 1
        t1 = k / self.control_hz  # exact to the last bit; d.time carries k additions' rounding

        error = None
        ww = self._warning_words
        if ((ww != self._no_warning_words if ww is not None else self._warnings_fired())
                or d.time < 0.5 * (t + self.control_dt)):
            error = self._warning_name()
        else:
            d.time = t1
        sens = self._sensors
        kernel = self._kernel
        if kernel is not None and error is None and sens.plain_sampling:
            block, row = sens.noise_slot()
            out = kernel.step(t1, p0, p1, a0, a1, block, row, self._distance,
                              self._piece_args)
            if out is not None:
                self._obs, reward, tipped, info, self._distance = out
                if self._off_terrain:
                    info["off_terrain"] = True
                if self.render_mode == "human":
                    self.render()
                return self._obs, reward, tipped, self._off_terrain, info
            noise = None if block is None else tuple(block[row].tolist())  # the same noise
        else:
            noise = False  # the Python path draws its own
        obs, reward, tipped, info = self._python_outputs(t1, p0, p1, noise, error)
        self._obs = obs
        if self.render_mode == "human":
            self.render()
        return obs, reward, tipped or error is not None, self._off_terrain, info

    def _python_outputs(self, t1: float, p0: float, p1: float,
                        noise: tuple[float, ...] | bool | None, error: str | None
                        ) -> tuple[dict[str, np.ndarray], float, bool, dict[str, Any]]:
        """The Python path of a step's outputs after the physics (the kernel's reference):
        (observation, reward, tipped, info) at time ``t1``, s, with the push ``p0, p1``, N·m,
        that was applied; ``noise`` is the sensors' noise row the kernel was given (None:
        ideal), or False to draw one here. Reads ``self._action``."""
        # Python floats, as the kernel reads them (a model returning numpy float32 scalars
        # would otherwise turn the arithmetic below into float32)
        self._push = push = (float(p0), float(p1))
        # frame angles as in ChairPhysics.frame_angles, from the live view of the frame's xmat
        r = self._frame_xmat.tolist()
        pitch = _atan2(r[6], _hypot(r[0], r[3]))
        s = self._sensordata.tolist()
        if error is None:
            f0, f1, f2, f3 = self._fall_ids  # as in ChairPhysics.fallen_part_on_ground
            tipped = (pitch - self._theta_tip > TIP_MARGIN_RAD
                      or s[f0] > 0 or s[f1] > 0 or s[f2] > 0 or s[f3] > 0)
        else:
            tipped = False
        truth = self._truth_get(s) + push
        sens = self._sensors
        m = (sens.sample_values(t1, truth) if noise is False
             else sens.sample_with(noise, truth))  # the noise the kernel was given
        obs, reward, info = self._outputs(m, s, t1, r, pitch, tipped, error)
        return obs, reward, tipped, info

    def render(self):
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; set render_mode=...")
            return None
        from wheelchair_env.rendering import render_frame, sync_viewer

        if self.render_mode == "rgb_array":
            if self._renderer is None:
                from wheelchair_env.rendering import make_renderer

                self._renderer = make_renderer(self.model, self.width, self.height)
            return render_frame(self._renderer, self.data)
        self._viewer = sync_viewer(self._viewer, self.model, self.data)
        return None

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        if self._viewer is not None:
            self._viewer.close()
            self._viewer = None

    # --- parts ----------------------------------------------------------------------------

    def set_rider(self, rider: RiderConfig | Mapping[str, float]) -> None:
        """Change the rider (mass, CoM, inertia) of this env in place, without a recompile.

        The model, ``chair_config`` and the chair summary ``chair`` (θtip, k, masses…) are
        updated as a rebuild with that rider would give them. Call :meth:`reset` next: the
        chair is placed and settled there.

        Args:
            rider: a :class:`RiderConfig`, or a mapping of its fields (missing ones default).

        Raises:
            ConfigError: the chair cannot stand with this rider, or it would tip backwards
                parked on this env's steepest terrain; the env is then left as it was.
        """
        rider = rider_config(rider)
        old = self.physics.config.rider
        self._use_summary(self.physics.set_rider(rider))
        try:
            self._check_terrain_supported()
        except ConfigError:
            self._use_summary(self.physics.set_rider(old))
            raise

    def _use_summary(self, summary: ChairSummary) -> None:
        """Adopt the chair summary (and config) of the physics after a rider change."""
        self.chair = summary
        self.chair_config = self.physics.config
        self._peak = summary.peak_motor_torque_nm
        self._theta_tip = summary.theta_tip_rad
        self._k = summary.k_rad_s
        self._rebuild_kernel()

    def set_parking_brake(self, on: bool) -> None:
        """Engage or release both parking brakes (wheels held relative to the frame)."""
        self.physics.set_parking_brake(on)

    def _warning_name(self) -> str:
        numbers = self._warning_numbers
        found = [_WARNINGS[i] for i in range(len(numbers)) if numbers[i] > 0]
        return ", ".join(found) if found else "simulation reset by MuJoCo (bad state)"

    def _obs_and_info(self, sample: tuple[float, ...]) -> tuple[dict[str, np.ndarray],
                                                                  dict[str, Any]]:
        """Observation and ``info`` of the current state (no tip or error check)."""
        obs, _, info = self._outputs(sample, self._sensordata.tolist(), self.data.time,
                                     self._frame_xmat.tolist(), self.physics.frame_angles()[0],
                                     False, None)
        return obs, info

    def _outputs(
        self, m: tuple[float, ...], s: list[float], t: float, r: list[float], pitch: float,
        tipped: bool, error: str | None,
    ) -> tuple[dict[str, np.ndarray], float, dict[str, Any]]:
        """Observation, reward and ``info`` from the 10 readings ``m`` (encoder, gyro,
        accelerometer, push rim), ``sensordata.tolist()``, the time, s, the frame's rotation
        matrix ``r`` (row-major, 9 floats) and its pitch, rad.

        Every array of both (the four readings, wheel speeds, push and motor torques) is a
        view of one new 16-float buffer: one allocation per step instead of seven.
        """
        rate = -s[self._gyro_y]
        phi = pitch - self._theta_tip
        w0, w1 = self._wheel_speed_ids
        rel0 = s[w0]
        rel1 = s[w1]
        x, y, _ = self._frame_xpos.tolist()
        # terrain.slope(x) and terrain.distance_along(x) (Piece.distance), piece cached.
        piece = self._piece
        if piece is None or not (piece.x0 <= x < piece.x1):
            piece = self._piece = self._piece_near(x)
            self._piece_cos = _cos(piece.slope)
            self._piece_normal = tuple(rotation(piece.slope, piece.cross)[:, 2].tolist())
            self._piece_args = (piece.x0, piece.x1, piece.s_ref, piece.x_ref, self._piece_cos,
                                *self._piece_normal,
                                piece.slope if not self._off_terrain else math.nan)
        distance = piece.s_ref + (x - piece.x_ref) / self._piece_cos
        slope = piece.slope if not self._off_terrain else math.nan
        # frame angles as in ChairPhysics.frame_angles
        r0, r1, _, r3, r4, _, _, r7, r8 = r
        roll = _atan2(r7, r8)
        heading = _atan2(r3, r0)
        # forward speed: the axle's velocity along the direction the wheels roll, in the
        # surface plane: axle axis (the frame's y axis) × surface normal, normalised
        n0, n1, n2 = self._piece_normal
        f0 = r4 * n2 - r7 * n1
        f1 = r7 * n0 - r1 * n2
        f2 = r1 * n1 - r4 * n0
        vx, vy, vz = self._root_vel.tolist()
        forward = (vx * f0 + vy * f1 + vz * f2) / _sqrt(f0 * f0 + f1 * f1 + f2 * f2)
        if error is None:
            progress = distance - self._distance
            self._distance = distance
        else:  # MuJoCo reset the state to qpos0: no progress from the failed state to that
            progress = 0.0
        p0, p1 = self._push
        w0 = p0 * rel0  # rider power per wheel, W, only positive work counts
        w1 = p1 * rel1
        rider_power = (w0 if w0 > 0.0 else 0.0) + (w1 if w1 > 0.0 else 0.0)
        # phase_plane.classify_region(phi, rate, k), inlined
        region = "C" if rate > -self._k * phi else ("A" if rate < 0.0 else "B")
        rc = self._reward_config
        peak = self._peak
        a0, a1 = self._action
        c0, c1 = self._caster_ids
        # readings, then ground-referenced wheel spin (speed relative to the frame minus its
        # pitch rate), push torque, motor torque
        buf = _frombuffer(_bytearray(_pack(*m, rel0 - rate, rel1 - rate, p0, p1, peak * a0,
                                           peak * a1)))
        obs = {"encoder": buf[_ENCODER], "gyro": buf[_GYRO], "accelerometer": buf[_ACCEL],
               "pushrim_torque": buf[_PUSHRIM]}
        info = {
            "time_s": t,
            "pitch_rad": pitch,
            "pitch_rate_rad_s": rate,
            "phi_rad": phi,
            "region": region,
            "roll_rad": roll,
            "heading_rad": heading,
            "wheel_speed_rad_s": buf[_WHEEL_SPEED],
            "forward_speed_m_s": forward,
            "distance_m": distance,
            "lateral_deviation_m": y,
            "slope_rad": slope,
            "casters_on_ground": s[c0] > 0 and s[c1] > 0,  # as ChairPhysics.casters_on_ground
            "push_torque_nm": buf[_PUSH_TORQUE],
            "motor_torque_nm": buf[_MOTOR_TORQUE],
            "rider_power_w": rider_power,
        }
        # CPython 3.11 builds a dict display of more than 16 items from two dicts (a merge):
        # item stores into the 16-item dict, which has room for 21, are cheaper.
        info["tipped"] = tipped
        info["reward_progress"] = r_progress = rc.progress_weight * progress
        info["reward_rider_effort"] = r_effort = -rc.effort_weight * rider_power * self.control_dt
        info["reward_tip"] = r_tip = -rc.tip_penalty if tipped else 0.0
        if error is not None:
            info["physics_error"] = error
        if self._off_terrain:
            info["off_terrain"] = True
        return obs, r_progress + r_effort + r_tip, info

    def _piece_near(self, x: float):
        """The terrain piece under ``x``; past either end of the built surface the end piece
        (its geometry extended: distance stays finite) with :attr:`_off_terrain` set."""
        pieces = self.terrain.profile.pieces
        piece = self.terrain.profile.piece_at(x)
        self._off_terrain = piece is None
        if piece is None:
            piece = pieces[0] if not x > pieces[0].x0 else pieces[-1]  # NaN x: the first
        return piece

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["_renderer"] = None
        state["_viewer"] = None
        # memoryviews (into data, not picklable): rebound by __setstate__
        state["_warning_words"] = state["_no_warning_words"] = state["_ctrl"] = None
        state["_kernel"] = None
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        state.setdefault("_use_kernel", True)  # pickled before the step kernel existed
        state.setdefault("_piece_args", None)
        if "_truth_ids" not in state:
            state["_truth_ids"] = _truth_ids(state["physics"])
        self.__dict__.update(state)
        # MjData unpickles as a copy: rebind the views that point into it.
        self.data = self.physics.data
        self._bind_views()
