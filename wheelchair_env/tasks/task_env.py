"""A benchmark task on :class:`~wheelchair_env.env.WheelchairEnv`: spec-driven reset and reward.

:class:`WheelchairTaskEnv` adds to the env, and only adds: a randomised start drawn from the seed
(rider, push timing, initial speed and heading), the task's reward terms in place of the default
reward, a success flag, and the task's own termination. Physics, sensors and the observation are
the env's. The six registered tasks (``wheelchair_env.tasks.envs``) differ only in their spec.

Only public parts of the base env are used: the drawn rider is put in with
:meth:`WheelchairEnv.set_rider` (in place, no recompile), and the drawn speed and heading are
the base env's rolling-start options of ``reset``.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import gymnasium as gym

from wheelchair_env.chair_config import ChairConfig, RiderConfig
from wheelchair_env.env import RESET_OPTIONS as ROLLING_START_OPTIONS
from wheelchair_env.env import WheelchairEnv, reset_options, start_options
from wheelchair_env.errors import ConfigError, check_number, check_range
from wheelchair_env.push import PushStrokes
from wheelchair_env.sensors import SensorConfig
from wheelchair_env.tasks.episode_stats import EpisodeStats
from wheelchair_env.tasks.randomization import EpisodeDraw, Randomization
from wheelchair_env.tasks.rewards import StepView
from wheelchair_env.tasks.specs import CONTROL_HZ, TaskSpec, get_task

RESET_OPTIONS: tuple[str, ...] = ("rider", "push_phase_s", *ROLLING_START_OPTIONS)
"""Keys of ``reset(options=...)`` that override one drawn part of the start (the rolling-start
keys are the base env's)."""

_BASE_REWARD_KEYS = ("reward_progress", "reward_rider_effort", "reward_tip")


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
        spec = get_task(task) if isinstance(task, str) else task
        if not isinstance(spec, TaskSpec):
            raise ConfigError("task", task, "a TaskSpec or a task id")
        check_range("reset_noise_scale", reset_noise_scale, 0.0, 1.0)
        if randomization is not None:
            if not isinstance(randomization, Randomization):
                raise ConfigError("randomization", randomization, "a Randomization or None")
            spec = replace(spec, randomization=randomization)
        if chair is not None and not isinstance(chair, ChairConfig):
            raise ConfigError("chair", chair, "a ChairConfig or None")
        nominal = spec.randomization.nominal_rider
        super().__init__(
            terrain=spec.terrain, terrain_params=dict(spec.terrain_params), push=spec.push,
            rider=nominal, chair=chair, sensors=sensors, control_hz=CONTROL_HZ,
            render_mode=render_mode, width=width, height=height,
        )
        self.task = spec
        if randomization is not None or not isinstance(task, str):
            self._check_riders_supported()  # the registered tasks' ranges are tested
        self.reset_noise_scale = float(reset_noise_scale)
        self.episode_stats = EpisodeStats(self.control_dt)
        self.start: EpisodeDraw | None = None

    def _check_riders_supported(self) -> None:
        """Refuse ranges whose extreme riders this terrain cannot hold (each would be refused
        at the reset that drew it; ≈ 4 ms per rider, so only for custom ranges)."""
        nominal = self.physics.config.rider
        try:
            for rider in self.task.randomization.rider_corners():
                try:
                    self.set_rider(rider)
                except ConfigError as e:
                    raise ConfigError(
                        "randomization", f"the extreme rider {rider.mass_kg:g} kg, CoM "
                        f"{rider.com_forward_m:g} m ahead, {rider.com_height_m:g} m up",
                        f"ranges whose every rider this task's terrain holds ({e})") from None
        finally:
            self.set_rider(nominal)

    # --- Gymnasium API ------------------------------------------------------------------

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        # Every option is checked before anything is changed (the generator included): a
        # refused reset changes nothing, and the next reset draws as if it had not happened.
        opts = reset_options(options, RESET_OPTIONS)
        start_options({k: opts[k] for k in ROLLING_START_OPTIONS if k in opts})
        push = self.task.push
        strokes = isinstance(push, PushStrokes)
        if "push_phase_s" in opts:
            if not strokes:
                raise ConfigError("options.push_phase_s", opts["push_phase_s"],
                                  f"only in tasks with push strokes ({self.task.env_id} has none)")
            # any finite delay (1e6 s is 11 days: a bound only to refuse inf)
            check_number("options.push_phase_s", opts["push_phase_s"], 0.0, 1e6, "s")
        if "rider" in opts and not isinstance(opts["rider"], RiderConfig):
            raise ConfigError("options.rider", opts["rider"], "a RiderConfig")

        # Whether the terrain can hold a given rider is known only once the model has it
        # (set_rider below), after the generator has drawn: refusing a rider given in
        # ``options`` puts the generator back. A refused *drawn* rider (a custom
        # randomization reaching past what the terrain holds) leaves it advanced, so that the
        # next unseeded reset draws another rider instead of the same one again.
        generator, generator_seed = self._np_random, self._np_random_seed
        given = "rider" in opts  # only then is there a state to put back
        state = generator.bit_generator.state if given and generator is not None else None
        gym.Env.reset(self, seed=seed)  # seeds np_random; the draws below come from it
        draw = self.task.randomization.draw(self.np_random, self.reset_noise_scale)
        phase = draw.push_phase_fraction * push.period_s if strokes else 0.0
        phase = float(opts.get("push_phase_s", phase))
        speed, heading = start_options({
            "initial_speed_m_s": opts.get("initial_speed_m_s", draw.initial_speed_m_s),
            "initial_heading_rad": opts.get("initial_heading_rad", draw.initial_heading_rad)})
        draw = replace(draw, rider=opts.get("rider", draw.rider), initial_speed_m_s=speed,
                       initial_heading_rad=heading)
        push_model = replace(push, phase_s=phase) if strokes else None
        if draw.rider != self.physics.config.rider:
            try:
                self.set_rider(draw.rider)  # refused (nothing changed) if the terrain cannot
            except ConfigError:             # hold it
                if given:
                    self._np_random, self._np_random_seed = generator, generator_seed
                    if generator is not None:
                        generator.bit_generator.state = state
                raise
        if push_model is not None:
            self.push_model = push_model
        self.start = draw

        obs, info = super().reset(seed=None, options={
            "initial_speed_m_s": draw.initial_speed_m_s,
            "initial_heading_rad": draw.initial_heading_rad})
        self.episode_stats.start(info)
        for key in _BASE_REWARD_KEYS:
            del info[key]
        for term in self.task.reward_terms:
            info[f"reward_{term.name}"] = 0.0
        info["is_success"] = False
        info["rider_mass_kg"] = draw.rider.mass_kg
        info["push_phase_s"] = phase
        return obs, info

    def step(self, action):
        obs, _, terminated, truncated, info = super().step(action)
        stats = self.episode_stats
        delta = stats.update(info)  # 0 on a physics error: the stats keep the last valid state
        motor = info["motor_torque_nm"]
        peak = self.chair.peak_motor_torque_nm
        error = "physics_error" in info  # MuJoCo's reset pose is at rest: speed, power 0
        view = StepView(
            delta_distance_m=delta,
            speed_m_s=float(info["forward_speed_m_s"]),
            rider_power_w=float(info["rider_power_w"]),
            motor_fraction=(float(motor[0]) / peak, float(motor[1]) / peak),
            heading_drift_rad=stats.heading_drift_rad,
            tipped=bool(info["tipped"]),
            dt=self.control_dt,
        )
        for key in _BASE_REWARD_KEYS:
            del info[key]
        reward = 0.0
        for term in self.task.reward_terms:
            r = term(view)
            info[f"reward_{term.name}"] = r
            reward += r
        finish = self.task.finish_distance_m
        finished = finish is not None and stats.distance_m >= finish
        info["is_success"] = not error and self.task.success(stats)
        return obs, reward, bool(terminated or finished), truncated, info
