"""Native Gymnasium vector envs over a :class:`~wheelchair_env.batch.ChairBatch` of N chairs.

``gym.make_vec("WheelchairSlope-v0", num_envs=N, vectorization_mode="vector_entry_point")``
returns a :class:`WheelchairVectorEnv`; each task id returns a :class:`WheelchairTaskVectorEnv`.
Env i of a vector env reset with seed s runs, bit for bit, as a single env reset with seed
s + i.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from wheelchair_core.errors import ConfigError, check_int, check_range
from wheelchair_env.batch import ChairBatch, ChairSetup, start_options
from wheelchair_env.chair_config import ChairConfig, RiderConfig
from wheelchair_env.env import observation_space
from wheelchair_env.push import PushModel
from wheelchair_env.reward import RewardConfig
from wheelchair_env.sensors import CHANNEL_SLICES, SensorConfig
from wheelchair_env.tasks.randomization import Randomization
from wheelchair_env.tasks.task_batch import START_KEYS, TaskBatch
from wheelchair_env.terrain import Terrain

_SET_ONLY = ("physics_error", "off_terrain")  # present in a single env's info only when set


def _seeds(seed: int | Sequence[int | None] | None, n: int) -> list[int | None]:
    """Per env its seed: s + i for an int s, the list itself, or None for each."""
    if seed is None:
        return [None] * n
    if isinstance(seed, int | np.integer) and not isinstance(seed, bool):
        return [int(seed) + i for i in range(n)]
    seeds = list(seed)
    if len(seeds) != n:
        raise ConfigError("seed", seed, f"None, an int, or a sequence of {n} seeds")
    return seeds


def _riders(rider: Any, n: int) -> list[Any]:
    """Per env its rider: one rider (a RiderConfig, a mapping or None) for all, or N."""
    if rider is None or isinstance(rider, RiderConfig | Mapping):
        return [rider] * n
    riders = list(rider)
    if len(riders) != n:
        raise ConfigError("rider", rider, f"one rider or a sequence of {n} riders")
    return riders


class _ChairVectorEnv(VectorEnv):
    """What both vector envs share: spaces, seeding, next-step autoreset, episode length,
    ``info`` in Gymnasium's vector convention, rendering."""

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 1000,  # noqa: RUF012
                "autoreset_mode": AutoresetMode.NEXT_STEP}
    _start_keys: tuple[str, ...] = ()  # info keys of a reset only
    def _attach(self, batch: ChairBatch, max_episode_steps: int | None,
                render_mode: str | None, width: int, height: int) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ConfigError("render_mode", render_mode, "None, 'human' or 'rgb_array'")
        check_range("width", width, 16, 4096, "pixels")
        check_range("height", height, 16, 4096, "pixels")
        if max_episode_steps is not None:
            check_int("max_episode_steps", max_episode_steps, 1, 1 << 40)
        self.batch = batch
        self.num_envs = batch.n
        self.max_episode_steps = max_episode_steps
        self.metadata = {**type(self).metadata, "render_fps": round(batch.control_hz)}
        self.render_mode = render_mode
        self.width, self.height = int(width), int(height)
        self.single_action_space = spaces.Box(batch.action_low.astype(np.float32),
                                              batch.action_high.astype(np.float32),
                                              dtype=np.float32)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        configs = batch.sensors.configs
        if any(c != configs[0] for c in configs):  # full scales differ: a space per env
            self.single_observation_space = observation_space(configs[0])
            self.observation_space = spaces.Dict({
                key: spaces.Box(batch.sensors.low[:, s], batch.sensors.high[:, s],
                                dtype=np.float64)
                for key, s in CHANNEL_SLICES.items()})
        else:
            self.single_observation_space = observation_space(configs[0])
            self.observation_space = batch_space(self.single_observation_space,
                                                 self.num_envs)
        self._rngs: list[np.random.Generator | None] = [None] * self.num_envs
        self._autoreset = np.zeros(self.num_envs, dtype=bool)
        self._elapsed = np.zeros(self.num_envs, dtype=np.int64)
        self._renderers: list[Any] = [None] * self.num_envs
        self._viewer: Any = None

    @property
    def models(self) -> list[Any]:
        """The N ``MjModel``, one per env."""
        return self.batch.models

    @property
    def datas(self) -> list[Any]:
        """The N ``MjData``, one per env."""
        return self.batch.datas

    @property
    def chairs(self) -> list[Any]:
        """The N chair summaries (``ChairSummary``: θtip, k, R, Jf, Bf, peak torque...), one
        per env, for the riders of the current episodes; a controller is reset with them."""
        return [ph.summary for ph in self.batch.physics]

    @property
    def control_dt(self) -> float:
        """Control period, s."""
        return self.batch.control_dt

    @property
    def n_substeps(self) -> int:
        """Physics steps per control step."""
        return self.batch.n_substeps

    # --- hooks of the plain and the task env ----------------------------------------------

    def _check_options(self, options: Any) -> Any:
        start_options(options)
        return options

    def _may_refuse(self, options: Any) -> bool:
        """Whether a reset with these checked options may still be refused after the
        generators have drawn (then they are put back)."""
        return False

    def _reset_chairs(self, idx: np.ndarray, options: Any
                      ) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
        return self.batch.reset(idx, [self._rngs[i] for i in idx.tolist()],
                                [options] * len(idx))

    def _step_chairs(self, actions: np.ndarray, active: np.ndarray
                     ) -> tuple[dict[str, np.ndarray], np.ndarray, np.ndarray, np.ndarray,
                                dict[str, np.ndarray]]:
        return self.batch.step(actions, active)

    # --- Gymnasium API ------------------------------------------------------------------

    def reset(self, *, seed: int | Sequence[int | None] | None = None,
              options: dict[str, Any] | None = None):
        """Reset every env (or those of ``options["reset_mask"]``), env i seeded with
        ``seed + i`` (a list: its own seed each; None: generators kept, made on first use);
        the other options are every env's reset options."""
        opts = dict(options) if isinstance(options, Mapping) else options
        mask = np.ones(self.num_envs, dtype=bool)
        if isinstance(opts, dict) and "reset_mask" in opts:
            mask = np.asarray(opts.pop("reset_mask"), dtype=bool).reshape(self.num_envs)
            opts = opts or None
        checked = self._check_options(opts)  # first: a refused reset changes nothing
        idx = np.flatnonzero(mask)
        seeds = _seeds(seed, self.num_envs)
        saved = None
        if self._may_refuse(checked):  # the generators and their states, to put back
            saved = [(self._rngs[i], None if self._rngs[i] is None
                      else self._rngs[i].bit_generator.state) for i in idx.tolist()]
        for i in idx.tolist():
            if seeds[i] is not None or self._rngs[i] is None:
                self._rngs[i], _ = seeding.np_random(seeds[i])
        try:
            obs, info = self._reset_chairs(idx, checked)
        except ConfigError:
            if saved is not None:
                for i, (rng, state) in zip(idx.tolist(), saved, strict=True):
                    self._rngs[i] = rng
                    if rng is not None:
                        rng.bit_generator.state = state
            raise
        self._autoreset[idx] = False
        self._elapsed[idx] = 0
        return obs, self._vector_info(info, mask, mask)

    def step(self, actions):
        a = np.asarray(actions, dtype=np.float64)
        if a.shape != (self.num_envs, 2):
            raise ValueError(f"actions must have shape ({self.num_envs}, 2), got {a.shape}")
        resetting = self._autoreset.copy()
        if resetting.any():
            idx = np.flatnonzero(resetting)
            self._reset_chairs(idx, None)
            self._elapsed[idx] = 0
        active = ~resetting
        obs, reward, terminated, truncated, info = self._step_chairs(a, active)
        self._elapsed[active] += 1
        if self.max_episode_steps is not None:
            truncated = truncated | (active & (self._elapsed >= self.max_episode_steps))
        self._autoreset = terminated | truncated
        if self.render_mode == "human":
            self.render()
        return obs, reward, terminated, truncated, self._vector_info(
            info, active, resetting)

    def _vector_info(self, info: dict[str, np.ndarray], present: np.ndarray,
                     reset: np.ndarray) -> dict[str, Any]:
        """Gymnasium's vector ``info``: each key's (N, ...) array and its ``_key`` mask of
        the envs whose single-env ``info`` has it (``present``: stepped; ``reset``: reset in
        this call; the start keys only there)."""
        out: dict[str, Any] = {}
        every = present | reset
        for key, value in info.items():
            if key in self._start_keys:
                mask = reset
            elif key in _SET_ONLY:
                mask = every & (value != "" if key == "physics_error" else value)
            else:
                mask = every
            out[key] = value
            out[f"_{key}"] = mask.copy()
        return out

    def render(self):
        """rgb_array: a tuple of the N envs' (height, width, 3) images; human: env 0 in a
        viewer window."""
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; set render_mode=...")
            return None
        from wheelchair_env.rendering import make_renderer, render_frame, sync_viewer

        if self.render_mode == "rgb_array":
            frames = []
            for i, ph in enumerate(self.batch.physics):
                if self._renderers[i] is None:
                    self._renderers[i] = make_renderer(ph.model, self.width, self.height)
                frames.append(render_frame(self._renderers[i], ph.data))
            return tuple(frames)
        ph = self.batch.physics[0]
        self._viewer = sync_viewer(self._viewer, ph.model, ph.data)
        return None

    def close_extras(self, **kwargs: Any) -> None:
        for r in self._renderers:
            if r is not None:
                r.close()
        self._renderers = [None] * self.num_envs
        if self._viewer is not None:
            self._viewer.close()
            self._viewer = None

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["_renderers"] = [None] * self.num_envs
        state["_viewer"] = None
        return state


class WheelchairVectorEnv(_ChairVectorEnv):
    """N power-assisted wheelchairs of ``WheelchairSlope-v0`` in one native vector env.

    ## Description
    The chairs of :class:`~wheelchair_env.env.WheelchairEnv`, stepped in lockstep by one
    :class:`~wheelchair_env.batch.ChairBatch` (one ``MjModel``/``MjData`` each); ``models``
    and ``datas`` are the lists of them. Env i reset with seed s + i runs, bit for bit, as
    a single env reset with that seed.

    ## Action Space
    ``Box(-1, 1, (N, 2), float32)``: per env the hub-motor commands of the single env.

    ## Observation Space
    ``Dict`` of (N, k) float64 arrays: ``encoder`` (N, 2) rad, ``gyro`` (N, 3) rad/s,
    ``accelerometer`` (N, 3) m/s², ``pushrim_torque`` (N, 2) N·m (``single_observation_space``
    is the single env's).

    ## Rewards
    Per env as the single env's (progress minus rider effort, tip penalty), (N,).

    ## Starting State
    As the single env's. ``reset(seed=s)`` seeds env i with s + i (a list: each its own);
    ``reset(options=...)`` gives every env the single env's options;
    ``options["reset_mask"]`` (N,) bool resets only those envs.

    ## Episode End
    As the single env's, and truncation after ``max_episode_steps`` steps (``gym.make_vec``
    passes the id's). Autoreset: Gymnasium's next-step mode (``metadata["autoreset_mode"]``
    is ``AutoresetMode.NEXT_STEP``): the step after an env ended resets it and returns its
    reset observation with reward 0, not terminated, not truncated. ``info`` follows
    Gymnasium's vector convention: each key an (N, ...) array with a ``_key`` mask of the
    envs that report it (``physics_error``, ``off_terrain`` only where set).

    ## Arguments
    | Parameter         | Type                   | Default   | Description                   |
    |-------------------|------------------------|-----------|-------------------------------|
    | num_envs          | int                    | 1         | N, the number of chairs       |
    | max_episode_steps | int                    | None      | truncate after this many steps|
    | rider             | RiderConfig, dict, seq | None      | one rider, or a sequence of N |
    | render_mode       | str                    | None      | "rgb_array" (a tuple of N     |
    |                   |                        |           | images) or "human" (env 0)    |
    The other arguments are the single env's (terrain, terrain_params, push, chair, sensors,
    control_hz, reward, width, height), the same for every env.

    ## Version History
    * v0: initial version.
    """

    def __init__(
        self,
        num_envs: int = 1,
        max_episode_steps: int | None = None,
        terrain: str | Terrain | None = "flat",
        terrain_params: Mapping[str, Any] | None = None,
        push: str | PushModel | Callable | None = "default",
        rider: RiderConfig | Mapping[str, float] | Sequence[Any] | None = None,
        chair: ChairConfig | None = None,
        sensors: str | SensorConfig | None = "default",
        control_hz: float = 1000.0,
        reward: RewardConfig | None = None,
        render_mode: str | None = None,
        width: int = 640,
        height: int = 480,
    ) -> None:
        n = check_int("num_envs", num_envs, 1, 1 << 20)
        setups = [ChairSetup(terrain=terrain, terrain_params=terrain_params, push=push,
                             rider=r, chair=chair, sensors=sensors) for r in _riders(rider, n)]
        self._attach(ChairBatch(setups, control_hz=control_hz, reward=reward),
                     max_episode_steps, render_mode, width, height)


class WheelchairTaskVectorEnv(_ChairVectorEnv):
    """N chairs of one benchmark task in one native vector env (the task ids'
    ``vector_entry_point``).

    ## Description
    The task of :class:`~wheelchair_env.tasks.task_env.WheelchairTaskEnv` over a
    :class:`~wheelchair_env.tasks.task_batch.TaskBatch` of N chairs: each env draws its own
    start (rider, push timing, speed, heading) from its own generator. Env i reset with
    seed s + i runs, bit for bit, as the single task env reset with that seed.

    ## Action Space
    ``Box(-1, 1, (N, 2), float32)``.

    ## Observation Space
    As :class:`WheelchairVectorEnv`.

    ## Rewards
    Per env the task's terms, (N,); each term in ``info`` as ``reward_<name>``.

    ## Starting State
    Per env as the single task env's; ``reset(options=...)`` gives every env the task's
    options (``rider``, ``push_phase_s``, rolling start); ``options["reset_mask"]`` resets
    only those envs. ``rider_mass_kg`` and ``push_phase_s`` are in ``info`` of the envs
    just reset.

    ## Episode End
    As the single task env's, truncation after ``max_episode_steps``, next-step autoreset
    (see :class:`WheelchairVectorEnv`).

    ## Arguments
    | Parameter         | Type             | Default   | Description                          |
    |-------------------|------------------|-----------|--------------------------------------|
    | task              | TaskSpec, str    |           | the task or its id                   |
    | num_envs          | int              | 1         | N                                    |
    | max_episode_steps | int              | None      | truncate after this many steps       |
    | reset_noise_scale | float            | 1.0       | scales the start randomisation, [0,1]|
    | randomization     | Randomization    | None      | other ranges (None: the task's)      |
    | sensors           | str, SensorConfig| "default" | one for all, or a sequence of N      |
    | chair             | ChairConfig      | None      | another chair (the rider is drawn)   |
    | render_mode       | str              | None      | "rgb_array" or "human"               |
    | width, height     | int              | 640, 480  | rgb_array image size, pixels         |

    ## Version History
    * v0: initial version.
    """

    def __init__(
        self,
        task: Any,
        num_envs: int = 1,
        max_episode_steps: int | None = None,
        *,
        reset_noise_scale: float = 1.0,
        randomization: Randomization | None = None,
        sensors: Any = "default",
        chair: ChairConfig | None = None,
        render_mode: str | None = None,
        width: int = 640,
        height: int = 480,
    ) -> None:
        n = check_int("num_envs", num_envs, 1, 1 << 20)
        self.task_batch = TaskBatch(task, n, reset_noise_scale=reset_noise_scale,
                                    randomization=randomization, sensors=sensors, chair=chair)
        self._attach(self.task_batch.batch, max_episode_steps, render_mode, width, height)

    _start_keys = START_KEYS

    @property
    def task(self) -> Any:
        """The task's spec."""
        return self.task_batch.spec

    def _check_options(self, options: Any) -> Any:
        return self.task_batch.check_options(options)

    def _may_refuse(self, options: Any) -> bool:
        # as the single task env: a rider given in options is refused only once the model has
        # it, after the draw, and the generators are then put back; a refused drawn rider
        # leaves them advanced, so that the next unseeded reset draws another
        return "rider" in options

    def _reset_chairs(self, idx: np.ndarray, options: Any
                      ) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
        tasks = self.task_batch
        opts = options if options is not None else {}
        rngs = [self._rngs[i] for i in idx.tolist()]
        rolling = [tasks.draw_start(i, rng, opts) for i, rng in zip(idx.tolist(), rngs,
                                                                    strict=True)]
        obs, info = self.batch.reset(idx, rngs, rolling)
        return obs, tasks.started(idx, info)

    def _step_chairs(self, actions: np.ndarray, active: np.ndarray
                     ) -> tuple[dict[str, np.ndarray], np.ndarray, np.ndarray, np.ndarray,
                                dict[str, np.ndarray]]:
        obs, _, terminated, truncated, info = self.batch.step(actions, active)
        reward, terminated, info = self.task_batch.stepped(terminated, info, active)
        info["rider_mass_kg"] = self.task_batch.rider_mass_kg.copy()
        info["push_phase_s"] = self.task_batch.push_phase_s.copy()
        return obs, reward, terminated, truncated, info
