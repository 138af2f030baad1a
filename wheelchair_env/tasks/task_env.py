"""A benchmark task as a single Gymnasium env: a :class:`~wheelchair_env.tasks.task_batch.
TaskBatch` of one chair.

:class:`WheelchairTaskEnv` is a :class:`~wheelchair_env.env.WheelchairEnv` whose start, reward,
success and termination are the task's; physics, sensors and the observation are the env's.
The six registered tasks (``wheelchair_env.tasks.envs``) differ only in their spec.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from wheelchair_core.errors import ConfigError
from wheelchair_env.chair_config import ChairConfig
from wheelchair_env.env import WheelchairEnv, single_info
from wheelchair_env.sensors import SensorConfig
from wheelchair_env.tasks.episode_stats import EpisodeStats
from wheelchair_env.tasks.randomization import EpisodeDraw, Randomization
from wheelchair_env.tasks.specs import TaskSpec
from wheelchair_env.tasks.task_batch import RESET_OPTIONS, TaskBatch

__all__ = ["RESET_OPTIONS", "WheelchairTaskEnv"]


class WheelchairTaskEnv(WheelchairEnv):
    """A benchmark task: the env driven by a :class:`TaskSpec` (see the six subclasses).

    Args:
        task: the spec, or a task id; subclasses pass their own.
        reset_noise_scale: multiplies every randomisation half-width, [0, 1]. Default 1; 0
            gives the exact nominal start (75 kg rider, push on time, at rest, aligned).
        randomization: replaces the task's ranges (None: the task's).
        sensors: ``"default"`` (realistic noise), ``"ideal"`` or a SensorConfig.
        chair: the chair (None: the default chair); its rider is the nominal rider of the ranges.
        render_mode: None, ``"rgb_array"`` or ``"human"``.
        width: rgb_array image width, pixels.
        height: rgb_array image height, pixels.
    """

    def __init__(
        self,
        task: TaskSpec | str,
        *,
        reset_noise_scale: float = 1.0,
        randomization: Randomization | None = None,
        sensors: str | SensorConfig | None = "default",
        chair: ChairConfig | None = None,
        render_mode: str | None = None,
        width: int = 640,
        height: int = 480,
    ) -> None:
        self.task_batch = TaskBatch(task, 1, reset_noise_scale=reset_noise_scale,
                                    randomization=randomization, sensors=sensors, chair=chair)
        self._attach(self.task_batch.batch, render_mode, width, height)

    @property
    def task(self) -> TaskSpec:
        """The task's spec."""
        return self.task_batch.spec

    @property
    def reset_noise_scale(self) -> float:
        """Multiplier of every randomisation half-width, [0, 1]."""
        return self.task_batch.reset_noise_scale

    @property
    def episode_stats(self) -> EpisodeStats:
        """The episode's statistics so far (a batch of one: (1,) arrays)."""
        return self.task_batch.stats

    @property
    def start(self) -> EpisodeDraw | None:
        """The start drawn at the last reset (None before the first)."""
        return self.task_batch.starts[0]

    # --- Gymnasium API ------------------------------------------------------------------

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        # Every option is checked before anything is changed (the generator included): a
        # refused reset changes nothing, and the next reset draws as if it had not happened.
        tasks = self.task_batch
        opts = tasks.check_options(options)
        # Whether the terrain can hold a given rider is known only once the model has it,
        # after the generator has drawn: refusing a rider given in ``options`` puts the
        # generator back. A refused *drawn* rider (a custom randomization reaching past what
        # the terrain holds) leaves it advanced, so that the next unseeded reset draws
        # another rider instead of the same one again.
        generator, generator_seed = self._np_random, self._np_random_seed
        given = "rider" in opts  # only then is there a state to put back
        state = generator.bit_generator.state if given and generator is not None else None
        gym.Env.reset(self, seed=seed)  # seeds np_random; the draws below come from it
        try:
            rolling = tasks.draw_start(0, self.np_random, opts)
        except ConfigError:
            if given:
                self._np_random, self._np_random_seed = generator, generator_seed
                if generator is not None:
                    generator.bit_generator.state = state
            raise
        obs, info = self.batch.reset((0,), (self.np_random,), (rolling,))
        info = tasks.started(np.zeros(1, dtype=np.intp), info)
        return {k: v[0] for k, v in obs.items()}, single_info(info)

    def _batch_step(self, action: np.ndarray) -> tuple[dict[str, np.ndarray], np.ndarray,
                                                        np.ndarray, np.ndarray,
                                                        dict[str, np.ndarray]]:
        obs, _, terminated, truncated, info = self.batch.step(action)
        reward, terminated, info = self.task_batch.stepped(terminated, info)
        return obs, reward, terminated, truncated, info
