"""``WheelchairSlope-v0``: a power-assisted manual wheelchair with rider on slopes and steps.

The env is a :class:`~wheelchair_env.batch.ChairBatch` of one chair: every computation of a
step lives there, once, as arrays; this module only drops the batch axis.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces

from wheelchair_core.chair_summary import ChairSummary
from wheelchair_core.errors import ConfigError, check_range
from wheelchair_env.batch import (
    MAX_INITIAL_SPEED_M_S,
    RESET_OPTIONS,
    TIP_MARGIN_RAD,
    ChairBatch,
    ChairSetup,
    reset_options,
    start_options,
)
from wheelchair_env.chair_config import ChairConfig, RiderConfig
from wheelchair_env.physics import ChairPhysics
from wheelchair_env.push import PushModel
from wheelchair_env.reward import RewardConfig
from wheelchair_env.sensors import SensorBatch, SensorConfig, observation_bounds
from wheelchair_env.terrain import Terrain

__all__ = ["MAX_INITIAL_SPEED_M_S", "RESET_OPTIONS", "TIP_MARGIN_RAD", "WheelchairEnv",
           "observation_space", "reset_options", "single_info", "start_options"]


def observation_space(config: SensorConfig) -> spaces.Dict:
    """The ``Dict`` observation space of one chair with sensors ``config`` (float64 boxes at
    the full scales)."""
    return spaces.Dict({key: spaces.Box(low, high, dtype=np.float64)
                        for key, (low, high) in observation_bounds(config).items()})


def single_info(info: Mapping[str, np.ndarray], i: int = 0) -> dict[str, Any]:
    """Chair ``i``'s ``info`` from a batch ``info``: Python scalars and (k,) arrays, with
    ``physics_error`` and ``off_terrain`` present only when set."""
    out: dict[str, Any] = {}
    for key, value in info.items():
        if value.ndim > 1:
            out[key] = value[i]
        else:
            out[key] = value.item(i)
    if not out["physics_error"]:
        del out["physics_error"]
    if not out["off_terrain"]:
        del out["off_terrain"]
    return out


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
        setup = ChairSetup(terrain=terrain, terrain_params=terrain_params, push=push,
                           rider=rider, chair=chair, sensors=sensors)
        self._attach(ChairBatch((setup,), control_hz=control_hz, reward=reward), render_mode,
                     width, height)

    def _attach(self, batch: ChairBatch, render_mode: str | None, width: int,
                height: int) -> None:
        """Run on ``batch`` (of one chair); spaces and rendering set up."""
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ConfigError("render_mode", render_mode, "None, 'human' or 'rgb_array'")
        check_range("width", width, 16, 4096, "pixels")
        check_range("height", height, 16, 4096, "pixels")
        self.batch = batch
        # one frame per step: Gymnasium's RecordVideo and HumanRendering play frames at
        # render_fps, so it must be the step rate for real-time playback (as MujocoEnv asserts)
        self.metadata = {**type(self).metadata, "render_fps": round(self.control_hz)}
        self.render_mode = render_mode
        self.width, self.height = int(width), int(height)
        self._renderer: Any = None
        self._viewer: Any = None
        self.action_space = spaces.Box(self.batch.action_low.astype(np.float32),
                                       self.batch.action_high.astype(np.float32),
                                       dtype=np.float32)
        self.observation_space = observation_space(self.sensor_config)

    # --- parts ----------------------------------------------------------------------------

    @property
    def physics(self) -> ChairPhysics:
        """The chair in its scene (model, data, named indices)."""
        return self.batch.physics[0]

    @property
    def model(self) -> mujoco.MjModel:
        """The chair's ``MjModel``."""
        return self.batch.physics[0].model

    @property
    def data(self) -> mujoco.MjData:
        """The chair's ``MjData``."""
        return self.batch.physics[0].data

    @property
    def chair(self) -> ChairSummary:
        """The chair's parameter summary (θtip, k, masses, peak motor torque...)."""
        return self.batch.physics[0].summary

    @property
    def chair_config(self) -> ChairConfig:
        """The chair and rider configuration."""
        return self.batch.physics[0].config

    @property
    def terrain(self) -> Terrain:
        """The path."""
        return self.batch.physics[0].terrain

    @property
    def sensors(self) -> SensorBatch:
        """The sensor model (a batch of one)."""
        return self.batch.sensors

    @property
    def sensor_config(self) -> SensorConfig:
        """The sensor configuration."""
        return self.batch.sensors.configs[0]

    @property
    def push_model(self) -> PushModel:
        """The rider; replace it with another PushModel (or a name or function) to change
        it; it is reset with the env."""
        return self.batch.push_models[0]

    @push_model.setter
    def push_model(self, push: PushModel | str | Callable) -> None:
        self.batch.set_push(0, push)

    @property
    def reward_config(self) -> RewardConfig:
        """The reward's weights; replace it with another :class:`RewardConfig` to change
        them."""
        return self.batch.reward_config

    @reward_config.setter
    def reward_config(self, reward: RewardConfig) -> None:
        self.batch.reward_config = reward

    @property
    def control_hz(self) -> float:
        """Control rate, Hz."""
        return self.batch.control_hz

    @property
    def control_dt(self) -> float:
        """Control period, s."""
        return self.batch.control_dt

    @property
    def n_substeps(self) -> int:
        """Physics steps per control step."""
        return self.batch.n_substeps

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
        self.batch.set_rider(0, rider)

    def set_parking_brake(self, on: bool) -> None:
        """Engage or release both parking brakes (wheels held relative to the frame)."""
        self.batch.set_parking_brake(0, on)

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
        start_options(options)  # first: a refused reset changes nothing
        super().reset(seed=seed)
        obs, info = self.batch.reset((0,), (self.np_random,), (options,))
        return {k: v[0] for k, v in obs.items()}, single_info(info)

    def step(self, action):
        a = np.asarray(action, dtype=np.float64)
        if a.shape != (2,):
            raise ValueError(f"action must have shape (2,), got {a.shape}")
        obs, reward, terminated, truncated, info = self._batch_step(a[None, :])
        if self.render_mode == "human":
            self.render()
        return ({k: v[0] for k, v in obs.items()}, reward.item(), terminated.item(),
                truncated.item(), single_info(info))

    def _batch_step(self, action: np.ndarray) -> tuple[dict[str, np.ndarray], np.ndarray,
                                                        np.ndarray, np.ndarray,
                                                        dict[str, np.ndarray]]:
        """One step of the batch of one with the (1, 2) ``action``: its batch outputs."""
        return self.batch.step(action)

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

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["_renderer"] = None
        state["_viewer"] = None
        return state
