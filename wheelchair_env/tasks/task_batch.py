"""A benchmark task over a :class:`~wheelchair_env.batch.ChairBatch`: the one implementation.

:class:`TaskBatch` adds to the batch, and only adds: a randomised start per chair drawn from
its generator (rider, push timing, initial speed and heading), the task's reward terms in place
of the default reward, a success flag and the task's own termination, all as (N,) arrays.
The single task env (a batch of one) and the vector task env both run on it.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np

from wheelchair_core.errors import ConfigError, check_number, check_range
from wheelchair_env.batch import RESET_OPTIONS as ROLLING_START_OPTIONS
from wheelchair_env.batch import ChairBatch, ChairSetup, reset_options, start_options
from wheelchair_env.chair_config import ChairConfig, RiderConfig
from wheelchair_env.push import PushStrokes
from wheelchair_env.tasks.episode_stats import EpisodeStats
from wheelchair_env.tasks.randomization import EpisodeDraw, Randomization
from wheelchair_env.tasks.rewards import StepView
from wheelchair_env.tasks.specs import CONTROL_HZ, TaskSpec, get_task

RESET_OPTIONS: tuple[str, ...] = ("rider", "push_phase_s", *ROLLING_START_OPTIONS)
"""Keys of a task's reset options that override one drawn part of the start (the rolling-start
keys are the base env's)."""

BASE_REWARD_KEYS: tuple[str, ...] = ("reward_progress", "reward_rider_effort", "reward_tip")
"""The base env's reward terms, replaced by the task's in ``info``."""

START_KEYS: tuple[str, ...] = ("rider_mass_kg", "push_phase_s")
"""``info`` keys of a task's reset only: the drawn rider's mass, kg, and push delay, s."""


def task_spec(task: TaskSpec | str, randomization: Randomization | None) -> TaskSpec:
    """The spec of ``task`` (a spec or an id) with ``randomization`` in place of its own.

    Raises:
        ConfigError: an unknown id, or arguments of the wrong type.
    """
    spec = get_task(task) if isinstance(task, str) else task
    if not isinstance(spec, TaskSpec):
        raise ConfigError("task", task, "a TaskSpec or a task id")
    if randomization is not None:
        if not isinstance(randomization, Randomization):
            raise ConfigError("randomization", randomization, "a Randomization or None")
        spec = replace(spec, randomization=randomization)
    return spec


class TaskBatch:
    """A task's start, reward, success and termination for the N chairs of a new batch.

    Args:
        task: the spec, or a task id.
        n: number of chairs.
        reset_noise_scale: multiplies every randomisation half-width, [0, 1].
        randomization: replaces the task's ranges (None: the task's).
        sensors: per chair (a sequence of N) or for all: ``"default"``, ``"ideal"`` or a
            SensorConfig.
        chair: the chair (None: the default chair); its rider is the nominal rider.

    Raises:
        ConfigError: a bad argument, or custom ranges with a rider the terrain cannot hold.
    """

    def __init__(self, task: TaskSpec | str, n: int = 1, *, reset_noise_scale: float = 1.0,
                 randomization: Randomization | None = None,
                 sensors: Any = "default", chair: ChairConfig | None = None) -> None:
        spec = task_spec(task, randomization)
        check_range("reset_noise_scale", reset_noise_scale, 0.0, 1.0)
        if chair is not None and not isinstance(chair, ChairConfig):
            raise ConfigError("chair", chair, "a ChairConfig or None")
        per_chair = (list(sensors) if isinstance(sensors, list | tuple) else [sensors] * n)
        if len(per_chair) != n:
            raise ConfigError("sensors", sensors, f"one sensor setting or a sequence of {n}")
        nominal = spec.randomization.nominal_rider
        self.spec = spec
        self.batch = ChairBatch(
            [ChairSetup(terrain=spec.terrain, terrain_params=dict(spec.terrain_params),
                        push=spec.push, rider=nominal, chair=chair, sensors=s)
             for s in per_chair],
            control_hz=CONTROL_HZ)
        if randomization is not None or not isinstance(task, str):
            self._check_riders_supported()  # the registered tasks' ranges are tested
        self.reset_noise_scale = float(reset_noise_scale)
        self.stats = EpisodeStats(self.batch.control_dt, n)
        self.starts: list[EpisodeDraw | None] = [None] * n
        self.rider_mass_kg = np.zeros(n)
        self.push_phase_s = np.zeros(n)

    def _check_riders_supported(self) -> None:
        """Refuse ranges whose extreme riders this terrain cannot hold (each would be refused
        at the reset that drew it; ≈ 4 ms per rider, so only for custom ranges)."""
        nominal = self.batch.physics[0].config.rider
        try:
            for rider in self.spec.randomization.rider_corners():
                try:
                    self.batch.set_rider(0, rider)
                except ConfigError as e:
                    raise ConfigError(
                        "randomization", f"the extreme rider {rider.mass_kg:g} kg, CoM "
                        f"{rider.com_forward_m:g} m ahead, {rider.com_height_m:g} m up",
                        f"ranges whose every rider this task's terrain holds ({e})") from None
        finally:
            self.batch.set_rider(0, nominal)

    def check_options(self, options: Any) -> dict[str, Any]:
        """A chair's reset options as a dict, every key and value checked (nothing drawn or
        changed): a refused reset changes nothing.

        Raises:
            ConfigError: naming the option.
        """
        opts = reset_options(options, RESET_OPTIONS)
        start_options({k: opts[k] for k in ROLLING_START_OPTIONS if k in opts})
        if "push_phase_s" in opts:
            if not isinstance(self.spec.push, PushStrokes):
                raise ConfigError("options.push_phase_s", opts["push_phase_s"],
                                  f"only in tasks with push strokes ({self.spec.env_id} has "
                                  "none)")
            # any finite delay (1e6 s is 11 days: a bound only to refuse inf)
            check_number("options.push_phase_s", opts["push_phase_s"], 0.0, 1e6, "s")
        if "rider" in opts and not isinstance(opts["rider"], RiderConfig):
            raise ConfigError("options.rider", opts["rider"], "a RiderConfig")
        return opts

    def draw_start(self, i: int, rng: np.random.Generator, opts: dict[str, Any]
                   ) -> dict[str, float]:
        """Draw chair ``i``'s start from ``rng`` (options ``opts`` from :meth:`check_options`
        fix parts of it), give the chair its rider and push; returns its rolling-start
        options for :meth:`ChairBatch.reset`.

        Raises:
            ConfigError: the terrain cannot hold the rider; the chair is left as it was (the
                generator has drawn).
        """
        push = self.spec.push
        strokes = isinstance(push, PushStrokes)
        draw = self.spec.randomization.draw(rng, self.reset_noise_scale)
        phase = draw.push_phase_fraction * push.period_s if strokes else 0.0
        phase = float(opts.get("push_phase_s", phase))
        speed, heading = start_options({
            "initial_speed_m_s": opts.get("initial_speed_m_s", draw.initial_speed_m_s),
            "initial_heading_rad": opts.get("initial_heading_rad", draw.initial_heading_rad)})
        draw = replace(draw, rider=opts.get("rider", draw.rider), initial_speed_m_s=speed,
                       initial_heading_rad=heading)
        if draw.rider != self.batch.physics[i].config.rider:
            self.batch.set_rider(i, draw.rider)  # refused (nothing changed) if not held
        if strokes:
            self.batch.set_push(i, replace(push, phase_s=phase))
        self.starts[i] = draw
        self.rider_mass_kg[i] = draw.rider.mass_kg
        self.push_phase_s[i] = phase
        return {"initial_speed_m_s": speed, "initial_heading_rad": heading}

    def started(self, chairs: np.ndarray, info: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        """Start the episode statistics of ``chairs`` from the batch's reset ``info``; returns
        the task's ``info`` of the batch (base reward terms replaced by the task's, 0 for the
        chairs just reset; ``is_success`` False there; :data:`START_KEYS`)."""
        self.stats.start(info, chairs)
        out = {k: v for k, v in info.items() if k not in BASE_REWARD_KEYS}
        for term in self.spec.reward_terms:
            out[f"reward_{term.name}"] = np.zeros(self.batch.n)
        out["is_success"] = np.zeros(self.batch.n, dtype=bool)
        out["rider_mass_kg"] = self.rider_mass_kg.copy()
        out["push_phase_s"] = self.push_phase_s.copy()
        return out

    def stepped(self, terminated: np.ndarray, info: dict[str, np.ndarray],
                active: np.ndarray | None = None
                ) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
        """The task's (reward (N,), terminated (N,), info) of a batch step with the base
        ``terminated`` and ``info``, for the ``active`` chairs (None: all; others 0, False)."""
        n = self.batch.n
        on = np.ones(n, dtype=bool) if active is None else np.asarray(active, dtype=bool)
        stats = self.stats
        delta = stats.update(info, on)  # 0 on a physics error: the stats keep the last state
        error = info["physics_error"] != ""  # MuJoCo's reset pose is at rest: speed, power 0
        peak = self.batch.peak_motor_torque_nm
        view = StepView(
            delta_distance_m=delta,
            speed_m_s=info["forward_speed_m_s"],
            rider_power_w=info["rider_power_w"],
            motor_fraction=info["motor_torque_nm"] / peak[:, None],
            heading_drift_rad=stats.heading_drift_rad,
            tipped=info["tipped"],
            dt=self.batch.control_dt,
        )
        out = {k: v for k, v in info.items() if k not in BASE_REWARD_KEYS}
        reward = np.zeros(n)
        for term in self.spec.reward_terms:
            r = np.where(on, term(view), 0.0)
            out[f"reward_{term.name}"] = r
            reward = reward + r
        finish = self.spec.finish_distance_m
        finished = on & (stats.distance_m >= finish) if finish is not None else np.zeros(n, bool)
        out["is_success"] = on & ~error & self.spec.success(stats)
        return reward, (terminated | finished) & on, out
