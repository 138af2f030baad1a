"""The batch core: N chairs stepped in lockstep, their outputs computed once, as arrays.

Every chair is its own :class:`~wheelchair_env.physics.ChairPhysics` (its own ``MjModel`` and
``MjData``: terrain, chair, rider and sensors may differ from chair to chair); the control
rate and the reward weights are shared. The per-chair Python loop holds only the MuJoCo calls
and one copy of ``sensordata`` (the model's sensors include the frame's axes, position and
velocity: everything the step reads) into a preallocated (N, ·) array; the riders with push
strokes, the sensor model, the ground truth, the tip and region tests and the reward are numpy
over the batch axis, elementwise, so chair i's numbers never depend on N or on its neighbours.
Signs and units: SPEC §2.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

from wheelchair_core.errors import ConfigError, check_number, check_range
from wheelchair_core.phase_plane import REGIONS, region_code
from wheelchair_env import names
from wheelchair_env.chair_config import ChairConfig, RiderConfig, make_chair_config, rider_config
from wheelchair_env.physics import (
    MAX_PHYSICS_TIMESTEP_S,
    ChairPhysics,
    all_touching,
    any_touching,
    frame_angles,
)
from wheelchair_env.push import (
    NoPush,
    PushModel,
    PushStrokes,
    StrokeArrays,
    make_push,
    stroke_torques,
)
from wheelchair_env.reward import RewardConfig
from wheelchair_env.sensors import CHANNEL_SLICES, SensorBatch, SensorConfig, make_sensor_config
from wheelchair_env.terrain import Terrain, make_terrain
from wheelchair_env.terrain_profile import rotation

TIP_MARGIN_RAD = 0.35
"""The chair counts as tipped once θp exceeds θtip by this much, rad (20°): far inside region C,
where neither rider nor motor can bring the CoM back in front of the axle; the handles or head
touching the ground also count."""

RESET_OPTIONS: tuple[str, ...] = ("initial_speed_m_s", "initial_heading_rad")
"""Keys of a chair's reset options: a rolling start."""

MAX_INITIAL_SPEED_M_S = 3.0
"""Largest rolling-start speed, m/s: above a running pace, beyond any manual chair in use."""

_WARNINGS = tuple(mujoco.mjtWarning(i).name for i in range(int(mujoco.mjtWarning.mjNWARNING)))

_REGION_NAMES = np.array(REGIONS)  # indexed by region_code

_SILENT = PushStrokes(peak_torque_nm=0.0)
"""The stroke parameters of a chair without push strokes: no torque."""

INFO_KEYS: tuple[str, ...] = (
    "time_s", "pitch_rad", "pitch_rate_rad_s", "phi_rad", "region", "roll_rad", "heading_rad",
    "wheel_speed_rad_s", "forward_speed_m_s", "distance_m", "lateral_deviation_m", "slope_rad",
    "casters_on_ground", "push_torque_nm", "motor_torque_nm", "rider_power_w", "tipped",
    "reward_progress", "reward_rider_effort", "reward_tip", "physics_error", "off_terrain",
)
"""Keys of :attr:`ChairBatch` ``info``, each an array with leading axis N."""


def _columns(*columns: int) -> np.ndarray:
    """Columns of ``sensordata`` as an index array (a list would be converted every step)."""
    return np.array(columns, dtype=np.intp)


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
    """(speed, m/s; heading, rad) of a rolling start from reset options, validated.

    Raises:
        ConfigError: an unknown key, a value that is not a number, or out of range.
    """
    opts = reset_options(options, RESET_OPTIONS)
    speed = check_number("options.initial_speed_m_s", opts.get("initial_speed_m_s", 0.0),
                         -MAX_INITIAL_SPEED_M_S, MAX_INITIAL_SPEED_M_S, "m/s")
    heading = check_number("options.initial_heading_rad", opts.get("initial_heading_rad", 0.0),
                           -math.pi / 2, math.pi / 2, "rad")
    return speed, heading


@dataclass(frozen=True)
class ChairSetup:
    """What may differ between the chairs of a batch (see :class:`ChairBatch`).

    Attributes:
        terrain: preset name (``wheelchair_env.terrain.PRESETS``), a Terrain, or None (flat).
        terrain_params: preset parameters, e.g. ``{"angle_deg": 6}``; None for none.
        push: the rider's push model: ``"none"``, ``"default"``, a PushModel or a function
            ``f(t, measured) -> (2,)`` N·m (see :func:`wheelchair_env.push.make_push`).
        rider: a RiderConfig, a mapping of its fields, or None (the default rider).
        chair: a ChairConfig or None (the default chair).
        sensors: ``"default"``, ``"ideal"`` or a SensorConfig.
    """

    terrain: str | Terrain | None = "flat"
    terrain_params: Mapping[str, Any] | None = None
    push: str | PushModel | Callable[..., Any] | None = "default"
    rider: RiderConfig | Mapping[str, float] | None = None
    chair: ChairConfig | None = None
    sensors: str | SensorConfig | None = "default"


def check_terrain_supported(physics: ChairPhysics) -> None:
    """Reject terrain so steep that the chair, parked facing uphill, would tip backwards, and
    a first segment too short to hold the parked chair (drive-wheel contact at x = 0, casters
    ``caster_base_m`` ahead, their wheels a radius further).

    Raises:
        ConfigError: naming the terrain's first segment or slope and the allowed range.
    """
    summary, terrain = physics.summary, physics.terrain
    caster_r = float(physics.model.geom(names.CASTER_WHEEL_GEOMS[0]).size[0])
    footprint = summary.caster_base_m + caster_r
    first_end = terrain.profile.pieces[0].x1
    if first_end < footprint:
        raise ConfigError(
            "terrain first segment (approach_m of the presets)", f"{first_end:.3f} m",
            f"at least {footprint:.3f} m, this chair's footprint from the drive-wheel "
            "contact to the front of the casters (the chair starts on the first segment)")
    limit = summary.static_stability_braked_rad
    steepest = max((abs(p.slope) for p in terrain.profile.pieces), default=0.0)
    if steepest >= limit:
        raise ConfigError(
            "terrain slope", f"{math.degrees(steepest):.2f}°",
            f"below {math.degrees(limit):.2f}°, this chair's static rear stability "
            "(steeper, the parked chair tips over backwards)")


class ChairBatch:
    """N wheelchairs with riders, stepped in lockstep; observations, rewards, terminations
    and ``info`` as arrays with a leading batch axis.

    Each chair has its own terrain, push model, rider, chair and sensors
    (:class:`ChairSetup`) and its own generator (given at :meth:`reset`); the control rate and
    the reward weights are shared. A step is MuJoCo's split step (``mj_step2``, the extra
    substeps, ``mj_step1``), so that what is read is the state after the step; chair i's clock
    reads exactly ``k / control_hz`` after k steps.

    Outputs of :meth:`reset` and :meth:`step` (fresh arrays every call):
        observation: ``{"encoder": (N, 2) rad, "gyro": (N, 3) rad/s, "accelerometer": (N, 3)
        m/s², "pushrim_torque": (N, 2) N·m}`` float64 (see
        :class:`~wheelchair_env.env.WheelchairEnv`); reward, terminated, truncated: (N,);
        info: a dict of arrays with leading axis N, keys :data:`INFO_KEYS`. A chair that did
        not take part in a call keeps its last outputs (reward 0, not terminated or
        truncated in :meth:`step`).

    Termination: tipped (θp > θtip + :data:`TIP_MARGIN_RAD`, or a part that only touches the
    ground in a fall does) or a MuJoCo warning (``info["physics_error"]`` names it, ``""``
    for none; MuJoCo has then reset that chair to the model's initial pose, the state fields
    describe that pose, and the step credits no progress). Truncation: the rear axle left the
    built terrain (``info["off_terrain"]``, ``slope_rad`` NaN).

    Args:
        setups: one :class:`ChairSetup` per chair (N ≥ 1).
        control_hz: control rate, Hz, [50, 4000].
        reward: the reward weights (None: ``RewardConfig()``).

    Raises:
        ConfigError: a bad setup (naming the field, prefixed ``chairs[i].`` for N > 1), a
            terrain a chair cannot start on, or a control rate out of range.
    """

    def __init__(self, setups: Sequence[ChairSetup], control_hz: float = 1000.0,
                 reward: RewardConfig | None = None) -> None:
        setups = tuple(setups)
        if not setups or not all(isinstance(s, ChairSetup) for s in setups):
            raise ConfigError("setups", setups, "a non-empty sequence of ChairSetup")
        check_range("control_hz", control_hz, 50.0, 4000.0, "Hz")
        self.control_hz = float(control_hz)
        self.control_dt = 1.0 / self.control_hz
        self.n_substeps = math.ceil(self.control_dt / MAX_PHYSICS_TIMESTEP_S - 1e-9)
        self.reward_config = reward if reward is not None else RewardConfig()
        n = len(setups)
        self.physics: list[ChairPhysics] = []
        self.push_models: list[PushModel] = []
        sensor_configs = []
        for i, s in enumerate(setups):
            try:
                terrain = make_terrain(s.terrain, **dict(s.terrain_params or {}))
                rider = dict(s.rider) if isinstance(s.rider, Mapping) else s.rider
                config = make_chair_config(s.chair, rider)
                ph = ChairPhysics(config, terrain, self.control_dt / self.n_substeps)
                check_terrain_supported(ph)
                sensor_configs.append(make_sensor_config(s.sensors))
                push = make_push(s.push)
            except ConfigError as e:
                if n == 1:
                    raise
                raise ConfigError(f"chairs[{i}].{e.field}", e.value, e.allowed) from None
            if any(push is p for p in self.push_models):  # a stateful model is not shared
                push = copy.deepcopy(push)
            self.physics.append(ph)
            self.push_models.append(push)
        self.sensors = SensorBatch(sensor_configs, self.control_dt)
        first = self.physics[0]
        for ph in self.physics[1:]:
            if (ph.model.nsensordata != first.model.nsensordata or ph.gyro != first.gyro
                    or ph.encoder != first.encoder or ph.accel != first.accel
                    or ph.fall_contact != first.fall_contact or ph.frame_axes != first.frame_axes
                    or ph.frame_position != first.frame_position
                    or ph.frame_velocity != first.frame_velocity):
                raise ConfigError("chairs", "models with different sensor layouts",
                                  "chairs whose models have the same sensors")
        self._gyro_y = first.gyro.start + 1
        self._axes = first.frame_axes
        self._position = first.frame_position
        self._velocity = first.frame_velocity
        # the frame's y axis (the axle) permuted for the cross product y × normal
        y = first.frame_axes.start + 3
        self._axle_yzx = _columns(y + 1, y + 2, y)
        self._axle_zxy = _columns(y + 2, y, y + 1)
        self._wheel_speed_ids = first.wheel_speed  # a slice: left, right
        self._caster_ids = _columns(*first.caster_contact)
        self._fall_ids = _columns(*first.fall_contact)
        self._truth_ids = _columns(*range(first.encoder.start, first.encoder.stop),
                                   *range(first.gyro.start, first.gyro.stop),
                                   *range(first.accel.start, first.accel.stop))
        self.action_low, self.action_high = (
            first.model.actuator_ctrlrange[first.motor_ids].T.copy())
        self._strokes = StrokeArrays([_SILENT] * n)  # rows of chairs without strokes: 0
        self._all = np.arange(n)
        self._steps = np.zeros(n, dtype=np.int64)  # control steps since each chair's reset
        self._rngs: list[np.random.Generator | None] = [None] * n
        # gathered state after the last step, per chair
        self._sensordata = np.zeros((n, first.model.nsensordata))
        self._warnings = np.zeros((n, len(_WARNINGS)), dtype=np.int32)
        # per chair: the chair's constants, and the terrain piece under its axle
        self._theta_tip = np.zeros(n)
        self._k = np.zeros(n)
        self._peak = np.zeros((n, 1))
        self._push_limit = np.array([[ph.push_limit_nm] for ph in self.physics])
        self._push_low = -self._push_limit
        for i in range(n):
            self._use_summary(i)
        self._piece_x0 = np.full(n, np.nan)  # nothing is inside: the first step looks it up
        self._piece_x1 = np.full(n, np.nan)
        self._piece_s_ref = np.zeros(n)
        self._piece_x_ref = np.zeros(n)
        self._piece_cos = np.ones(n)
        self._piece_slope = np.zeros(n)
        self._normal_zxy = np.zeros((n, 3))  # the surface normal, permuted for y × normal
        self._normal_yzx = np.zeros((n, 3))
        self._off_terrain = np.zeros(n, dtype=bool)
        self._distance = np.zeros(n)  # distance along the path at the last step, m
        self._readings = np.zeros((n, 10))
        self._info: dict[str, np.ndarray] = {}
        self._bind_views()

    # --- parts ----------------------------------------------------------------------------

    @property
    def n(self) -> int:
        """Number of chairs."""
        return len(self.physics)

    @property
    def models(self) -> list[mujoco.MjModel]:
        """The N ``MjModel``, one per chair."""
        return [ph.model for ph in self.physics]

    @property
    def datas(self) -> list[mujoco.MjData]:
        """The N ``MjData``, one per chair."""
        return [ph.data for ph in self.physics]

    @property
    def peak_motor_torque_nm(self) -> np.ndarray:
        """(N,) each chair's peak hub-motor torque, N·m (a copy)."""
        return self._peak[:, 0].copy()

    @property
    def steps(self) -> np.ndarray:
        """(N,) control steps since each chair's reset (a copy)."""
        return self._steps.copy()

    @property
    def reward_config(self) -> RewardConfig:
        """The reward's weights, shared by every chair; replace it to change them."""
        return self._reward_config

    @reward_config.setter
    def reward_config(self, reward: RewardConfig) -> None:
        if not isinstance(reward, RewardConfig):
            raise ConfigError("reward", reward, "a RewardConfig or None")
        self._reward_config = reward

    def set_push(self, i: int, push: str | PushModel | Callable[..., Any] | None) -> None:
        """Give chair ``i`` another push model (see :func:`~wheelchair_env.push.make_push`);
        it takes effect at the next step, is reset with the chair.

        Raises:
            ConfigError: an unknown name or type; nothing is changed.
        """
        self.push_models[i] = make_push(push)
        self._use_push(i)

    def set_rider(self, i: int, rider: RiderConfig | Mapping[str, float]) -> None:
        """Change chair ``i``'s rider (mass, CoM, inertia) in place, without a recompile, as
        a rebuild with that rider would give it; reset the chair next.

        Raises:
            ConfigError: the chair cannot stand with this rider, or it would tip backwards
                parked on its steepest terrain; the chair is then left as it was.
        """
        rider = rider_config(rider)
        ph = self.physics[i]
        old = ph.config.rider
        ph.set_rider(rider)
        try:
            check_terrain_supported(ph)
        except ConfigError:
            ph.set_rider(old)
            raise
        finally:
            self._use_summary(i)

    def set_parking_brake(self, i: int, on: bool) -> None:
        """Engage or release both parking brakes of chair ``i`` (wheels held to the frame)."""
        self.physics[i].set_parking_brake(on)

    def _use_summary(self, i: int) -> None:
        summary = self.physics[i].summary
        self._theta_tip[i] = summary.theta_tip_rad
        self._k[i] = summary.k_rad_s
        self._peak[i] = summary.peak_motor_torque_nm

    def _use_push(self, i: int) -> None:
        """Sort chair ``i``'s rider: push strokes (evaluated for the batch at once), no push,
        or another model (called alone, with the readings when it may use them)."""
        model = self.push_models[i]
        strokes = type(model) is PushStrokes
        self._strokes.put(i, model if strokes else _SILENT)
        others = [j for j in self._other_push if j != i]
        if not strokes and type(model) is not NoPush:
            others = sorted([*others, i])
        self._other_push = others
        self._reads_obs[i] = not isinstance(model, NoPush | PushStrokes)

    def _bind_views(self) -> None:
        """Live views into each chair's ``MjData`` (rebound after unpickling)."""
        self._warning_numbers = [ph.data.warning.number for ph in self.physics]
        # per chair: model, data, and the views step writes and gathers
        self._views = [(ph.model, ph.data, ph.data.ctrl[:4], ph.data.sensordata)
                       for ph in self.physics]
        self._reads_obs = [False] * self.n
        self._other_push: list[int] = []
        for i in range(self.n):
            self._use_push(i)

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        del state["_warning_numbers"]  # views into the MjData, which unpickles as a copy
        del state["_views"]
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._bind_views()

    # --- reset and step -------------------------------------------------------------------

    def reset(self, chairs: Sequence[int] | np.ndarray, rngs: Sequence[np.random.Generator],
              options: Sequence[Mapping[str, Any] | None] | None = None
              ) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
        """Restart the chairs ``chairs``, each from its generator; the others are left alone.

        Each chair is placed at path coordinate 0, settled 0.3 s with its parking brakes on
        and observed parked (the clock at 0); the brakes are released after the observation,
        so its first step starts free. A rolling start (``options[j]`` with
        ``initial_speed_m_s`` v, + forward, |v| ≤ 3 m/s, and/or ``initial_heading_rad`` h,
        + left, |h| ≤ π/2) is released, turned by h about the surface normal and set rolling
        at v before it is observed.

        Args:
            chairs: indices of the chairs to restart, ascending, no repeats.
            rngs: each chair's generator: its sensor noise and push randomness from now on.
            options: per chair its rolling-start options or None.

        Returns:
            (observation, info) of the whole batch.

        Raises:
            ConfigError: bad options (naming the key); checked for every chair before any
                chair is changed.
        """
        idx = np.asarray(chairs, dtype=np.intp).reshape(-1)
        if len(rngs) != len(idx) or (options is not None and len(options) != len(idx)):
            raise ValueError("reset needs one generator (and one options entry) per chair")
        starts = [start_options(None if options is None else options[j])
                  for j in range(len(idx))]
        for j, i in enumerate(idx.tolist()):
            speed, heading = starts[j]
            ph = self.physics[i]
            ph.place_at_start(0.0)
            rolling = speed != 0.0 or heading != 0.0
            ph.settle(release=rolling)
            if rolling:
                ph.set_rolling(speed, heading)
            self._rngs[i] = rngs[j]
            self.sensors.reset(i, rngs[j])
            self.push_models[i].reset(rngs[j])
            self._steps[i] = 0
            self._gather(i, ph.data)
        self._piece_x0[idx] = np.nan  # looked up anew
        self._off_terrain[idx] = False
        x = self._sensordata[idx, self._position.start]
        self._locate(idx, idx, x)
        self._distance[idx] = self._piece_s_ref[idx] + (x - self._piece_x_ref[idx]) / \
            self._piece_cos[idx]
        zero = np.zeros((len(idx), 2))
        obs, info = self._outputs(idx, zero, zero, False, {})
        for j, i in enumerate(idx.tolist()):
            if starts[j] == (0.0, 0.0):
                self.physics[i].set_parking_brake(False)
        return obs, info

    def step(self, action: np.ndarray, active: np.ndarray | None = None
             ) -> tuple[dict[str, np.ndarray], np.ndarray, np.ndarray, np.ndarray,
                        dict[str, np.ndarray]]:
        """Advance the active chairs by one control period.

        Args:
            action: (N, 2) hub-motor commands, fraction of each chair's peak torque, + forward;
                clipped to [−1, 1]. Rows of inactive chairs are ignored.
            active: (N,) bool, the chairs to step (None: all); the others keep their state and
                outputs.

        Returns:
            (observation, reward, terminated, truncated, info) of the whole batch.

        Raises:
            ValueError: an action of the wrong shape or not finite, or a push model giving a
                torque that is not finite; raised before any chair moves.
        """
        a = np.asarray(action, dtype=np.float64)
        n = self.n
        if a.shape != (n, 2):
            raise ValueError(f"action must have shape ({n}, 2), got {a.shape}")
        idx = self._all if active is None else np.flatnonzero(active)
        every = len(idx) == n
        if not every:
            a = a[idx]
        if not np.isfinite(a).all():
            raise ValueError(f"action must be finite, got {a.tolist()}")
        a = np.minimum(np.maximum(a, self.action_low), self.action_high)
        t0 = self._steps / self.control_hz  # (N,) each chair's clock, s
        push = stroke_torques(self._strokes, t0)  # (N, 2), N·m; 0 for chairs without strokes
        if self._other_push:
            self._other_torques(push, t0, None if every else active)
        push = np.minimum(np.maximum(push, self._push_low), self._push_limit)
        if not every:
            push, t0 = push[idx], t0[idx]
        ctrl = np.concatenate((a, push), axis=1)
        self._steps[idx] += 1
        t1 = self._steps / self.control_hz  # exact; d.time carries k additions' rounding
        times = (t1 if every else t1[idx]).tolist()
        half = 0.5 * self.control_dt
        reset_by_mujoco: dict[int, float] = {}  # chair: MuJoCo's clock, back near 0
        sub = self.n_substeps - 1
        views, sd = self._views, self._sensordata
        for j, i in enumerate(idx.tolist()):
            m, d, c, d_sd = views[i]
            c[:] = ctrl[j]
            # mj_step split so that what is read is the state *after* the step: mj_step2
            # finishes the step begun by the last mj_step1 (acceleration with this ctrl, then
            # the integration), mj_step1 computes positions, velocities and their sensors at
            # the new state. The trajectory is mj_step's, bit for bit.
            mujoco.mj_step2(m, d)
            if sub:
                mujoco.mj_step(m, d, sub)
            mujoco.mj_step1(m, d)
            if d.time < times[j] - half:
                reset_by_mujoco[i] = d.time
            d.time = times[j]
            sd[i] = d_sd
        # the chairs that failed: a MuJoCo warning (the counters of the stepped chairs,
        # gathered and tested at once), or MuJoCo's reset of a bad state
        numbers = self._warning_numbers
        if every:
            warn = np.concatenate(numbers, out=self._warnings.reshape(-1))
        else:
            warn = np.array([numbers[i] for i in idx.tolist()], dtype=np.int32)
        errors: dict[int, str] = {}
        if warn.any() or reset_by_mujoco:
            failed = np.flatnonzero(warn.reshape(len(idx), len(_WARNINGS)).any(axis=1))
            for i in sorted({*idx[failed].tolist(), *reset_by_mujoco}):
                errors[i] = self._warning_name(i)
                if i in reset_by_mujoco:
                    self.physics[i].data.time = reset_by_mujoco[i]  # MuJoCo's, as it reset it
        obs, info = self._outputs(idx, a, push, True, errors)
        if every:
            reward = info["reward_progress"] + info["reward_rider_effort"] + info["reward_tip"]
            terminated = info["tipped"] | (info["physics_error"] != "") if errors else \
                info["tipped"].copy()
            truncated = info["off_terrain"].copy()
        else:
            reward = np.zeros(n)
            terminated = np.zeros(n, dtype=bool)
            truncated = np.zeros(n, dtype=bool)
            reward[idx] = (info["reward_progress"][idx] + info["reward_rider_effort"][idx]
                           + info["reward_tip"][idx])
            terminated[idx] = info["tipped"][idx] | (info["physics_error"][idx] != "")
            truncated[idx] = info["off_terrain"][idx]
        return obs, reward, terminated, truncated, info

    def _other_torques(self, push: np.ndarray, t: np.ndarray, active: np.ndarray | None
                       ) -> None:
        """Write into ``push`` (N, 2) the torques of the active chairs whose rider is neither
        push strokes nor no push, one call each, at their clocks ``t`` (N,) s.

        Raises:
            ValueError: a torque that is not finite.
        """
        readings = self._readings
        for i in self._other_push:
            if active is not None and not active[i]:
                continue
            model = self.push_models[i]
            if self._reads_obs[i]:
                row = readings[i]
                measured = {name: row[s] for name, s in CHANNEL_SLICES.items()}
            else:
                measured = {}
            push[i] = model.torques(float(t[i]), measured)
            if not np.isfinite(push[i]).all():
                raise ValueError(f"push model {model!r} gave torques {push[i].tolist()} at "
                                 f"t = {t[i]} s; they must be finite")

    def _gather(self, i: int, d: mujoco.MjData) -> None:
        """Copy chair ``i``'s sensordata into the batch array."""
        self._sensordata[i] = d.sensordata

    def _warning_name(self, i: int) -> str:
        numbers = self._warning_numbers[i]
        found = [_WARNINGS[k] for k in range(len(numbers)) if numbers[k] > 0]
        return ", ".join(found) if found else "simulation reset by MuJoCo (bad state)"

    def _locate(self, idx: np.ndarray, sel: slice | np.ndarray, x: np.ndarray) -> None:
        """Look up the terrain piece under the axle of the chairs ``idx`` (rows ``sel`` of the
        batch arrays) whose cached piece does not hold ``x``; past either end of the built
        surface the end piece (its geometry extended: distance stays finite) with the chair's
        off-terrain flag set."""
        inside = (self._piece_x0[sel] <= x) & (x < self._piece_x1[sel])
        if inside.all():
            return
        for j in np.flatnonzero(~inside).tolist():
            i = int(idx[j])
            xi = float(x[j])
            profile = self.physics[i].terrain.profile
            piece = profile.piece_at(xi)
            self._off_terrain[i] = piece is None
            if piece is None:
                pieces = profile.pieces
                piece = pieces[0] if not xi > pieces[0].x0 else pieces[-1]  # NaN x: the first
            self._piece_x0[i] = piece.x0
            self._piece_x1[i] = piece.x1
            self._piece_s_ref[i] = piece.s_ref
            self._piece_x_ref[i] = piece.x_ref
            self._piece_cos[i] = math.cos(piece.slope)
            self._piece_slope[i] = piece.slope
            normal = rotation(piece.slope, piece.cross)[:, 2]
            self._normal_zxy[i] = normal[[2, 0, 1]]
            self._normal_yzx[i] = normal[[1, 2, 0]]

    def _outputs(self, idx: np.ndarray, action: np.ndarray, push: np.ndarray,
                 stepped: bool, errors: Mapping[int, str]
                 ) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
        """Observation and info of the chairs ``idx`` from their gathered state, the applied
        ``action`` (n, 2) and ``push`` (n, 2) N·m; ``stepped`` False at a reset (no tip
        test), ``errors`` the MuJoCo warnings by chair. Merged into the batch's last outputs."""
        n = len(idx)
        every = n == self.n
        sel = slice(None) if every else idx
        s = self._sensordata[sel]
        error_names = np.full(n, "", dtype=object)
        if errors:
            error = np.zeros(n, dtype=bool)
            for i, name in errors.items():
                j = i if every else int(np.searchsorted(idx, i))
                error[j] = True
                error_names[j] = name
        rate = -s[:, self._gyro_y]
        pitch, roll, heading = frame_angles(s[:, self._axes])
        phi = pitch - self._theta_tip[sel]
        if stepped:
            tipped = (phi > TIP_MARGIN_RAD) | any_touching(s, self._fall_ids)
            if errors:
                tipped &= ~error
        else:
            tipped = np.zeros(n, dtype=bool)
        pos = s[:, self._position]
        x = pos[:, 0]
        self._locate(idx, sel, x)
        distance = self._piece_s_ref[sel] + (x - self._piece_x_ref[sel]) / self._piece_cos[sel]
        off = self._off_terrain[sel]
        slope = np.where(off, np.nan, self._piece_slope[sel])
        # forward speed: the axle's velocity along the direction the wheels roll, in the
        # surface plane: axle axis (the frame's y axis) × surface normal, normalised
        f = (s[:, self._axle_yzx] * self._normal_zxy[sel]
             - s[:, self._axle_zxy] * self._normal_yzx[sel])
        vf = s[:, self._velocity] * f
        ff = f * f
        forward = (vf[:, 0] + vf[:, 1] + vf[:, 2]) / np.sqrt(ff[:, 0] + ff[:, 1] + ff[:, 2])
        progress = distance - self._distance[sel]
        if errors:  # MuJoCo reset a failed chair to qpos0: no progress from there to that
            progress[error] = 0.0
            self._distance[sel] = np.where(error, self._distance[sel], distance)
        else:
            self._distance[sel] = distance
        rel = s[:, self._wheel_speed_ids]  # wheel speed relative to the frame, rad/s
        power = np.maximum(push * rel, 0.0)  # rider power per wheel, only positive work, W
        rider_power = power[:, 0] + power[:, 1]
        rc = self._reward_config
        t = self._steps[sel] / self.control_hz
        truth = np.concatenate((s[:, self._truth_ids], push), axis=1)
        readings = self.sensors.measure(t, truth, None if every else idx)
        new = {
            "time_s": t,
            "pitch_rad": pitch,
            "pitch_rate_rad_s": rate,
            "phi_rad": phi,
            "region": _REGION_NAMES[region_code(phi, rate, self._k[sel])],
            "roll_rad": roll,
            "heading_rad": heading,
            "wheel_speed_rad_s": rel - rate[:, None],  # ground-referenced wheel spin
            "forward_speed_m_s": forward,
            "distance_m": distance,
            "lateral_deviation_m": pos[:, 1].copy(),
            "slope_rad": slope,
            "casters_on_ground": all_touching(s, self._caster_ids),
            "push_torque_nm": push,
            "motor_torque_nm": self._peak[sel] * action,
            "rider_power_w": rider_power,
            "tipped": tipped,
            "reward_progress": rc.progress_weight * progress,
            "reward_rider_effort": -rc.effort_weight * rider_power * self.control_dt,
            "reward_tip": np.where(tipped, -rc.tip_penalty, 0.0),
            "physics_error": error_names,
            "off_terrain": off.copy(),
        }
        if every:
            self._readings = readings
            self._info = new
        else:
            if not self._info:  # the first reset of some chairs: the others read zeros
                self._readings = np.zeros((self.n, 10))
                self._info = {k: np.zeros((self.n, *v.shape[1:]), dtype=v.dtype)
                              for k, v in new.items()}
                self._info["physics_error"][:] = ""
            merged = self._readings.copy()
            merged[idx] = readings
            self._readings = merged
            info = {}
            for k, v in self._info.items():
                out = v.copy()
                out[idx] = new[k]
                info[k] = out
            self._info = info
        y = self._readings
        obs = {name: y[:, s] for name, s in CHANNEL_SLICES.items()}
        return obs, dict(self._info)
