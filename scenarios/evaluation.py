"""Evaluate a policy on a Gymnasium task over fixed seeds: returns, success, scenario metrics.

>>> from scenarios.evaluation import evaluate
>>> result = evaluate("paper", "WheelchairHillClimb-v0", episodes=10, seed=0)
>>> result.summary()["return_mean"]

Episode ``i`` of an evaluation resets the env with seed ``seed + i`` (the Gymnasium vector-env
convention), so results depend on ``seed`` and ``episodes`` only: the same with ``jobs=1`` as
with ``jobs=4``. Each process keeps one env per (task id, episode length, env kwargs)
(:class:`EnvCache`) and resets it with the episode's seed: a task env's reset redraws and
re-places everything (the rider is swapped in place, bit-identical to a fresh compile), so an
episode on a reused env equals one on a fresh env whatever ran on it before (tested).

Whole episodes run in warm worker processes (``jobs``, :func:`scenarios.pool.process_pool`),
longest first (by episode length) so that the last ones to finish are short. That is where the
speed is: one 1 kHz step of a task env costs 0.05–0.07 ms (``benchmarks/tasks.py``, motors
off), far less than what ``gymnasium.vector.AsyncVectorEnv`` spends on inter-process traffic
per step (0.75–0.9 ms measured here), so vectorisation is for API compatibility and processes
running whole episodes are for speed.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from concurrent.futures import as_completed
from dataclasses import dataclass, field
from multiprocessing.reduction import ForkingPickler
from typing import Any

import gymnasium as gym
import numpy as np

from scenarios.eval_policies import make_policy, policy_name
from wheelchair_env.errors import ConfigError, check_int, check_range
from wheelchair_env.tasks.episode_stats import EPISODE_METRICS, EpisodeStats

MAX_SEED = 2**63 - 1
"""Largest episode seed: numpy's SeedSequence takes any non-negative integer; this keeps every
seed in a signed 64-bit column of ``episodes.csv``."""
MAX_JOBS = 256
"""Most worker processes: far beyond the cores of any machine this runs on, a typo guard."""
MAX_EPISODES = 10**6
"""Most episodes per (task, policy): far beyond any useful evaluation, a guard against typos."""
MAX_EPISODE_STEPS = 10**7
"""Longest episode, steps (≈ 2.8 h at 1 kHz): a guard against typos, tasks are ≤ 30 s."""

SUMMARY_METRICS: tuple[str, ...] = ("rider_work_j", "motor_work_j", "rollback_m",
                                    "distance_m", "max_speed_m_s", "abs_heading_drift_rad")
"""Episode metrics averaged over episodes in :meth:`EvaluationResult.summary`."""


@dataclass(frozen=True)
class EpisodeResult:
    """One evaluated episode.

    Attributes:
        seed: the env's reset seed.
        episode_return: sum of rewards.
        length: steps run.
        success: the task's ``info["is_success"]`` at the last step (envs without one: not
            tipped).
        terminated: ended by the env (tip, physics error, finish) rather than the time limit.
        metrics: :data:`~wheelchair_env.tasks.episode_stats.EPISODE_METRICS`, SI units.
    """

    seed: int
    episode_return: float
    length: int
    success: bool
    terminated: bool
    metrics: Mapping[str, float | bool]


@dataclass(frozen=True)
class EvaluationResult:
    """All episodes of one policy on one task.

    Attributes:
        env_id: the task.
        policy: the policy's label.
        seed: the first episode seed.
        episodes: the episodes, in seed order.
    """

    env_id: str
    policy: str
    seed: int
    episodes: tuple[EpisodeResult, ...] = field(default_factory=tuple)

    def summary(self) -> dict[str, Any]:
        """Mean ± std (population) of the return, rates, and metric means over the episodes."""
        eps = self.episodes
        returns = np.array([e.episode_return for e in eps])
        out: dict[str, Any] = {
            "env_id": self.env_id,
            "policy": self.policy,
            "episodes": len(eps),
            "return_mean": float(returns.mean()),
            "return_std": float(returns.std()),
            "success_rate": float(np.mean([e.success for e in eps])),
            "tip_rate": float(np.mean([bool(e.metrics["tipped"]) for e in eps])),
            "length_mean": float(np.mean([e.length for e in eps])),
        }
        for name in SUMMARY_METRICS:
            if name == "abs_heading_drift_rad":
                values = [abs(e.metrics["heading_drift_rad"]) for e in eps]
            else:
                values = [e.metrics[name] for e in eps]
            out[f"{name}_mean"] = float(np.mean(values))
        return out


def _make_env(env_id: str, max_episode_steps: int | None,
              env_kwargs: Mapping[str, Any]) -> gym.Env:
    from wheelchair_env.tasks import register_tasks

    register_tasks()
    import wheelchair_env  # noqa: F401  (registers WheelchairSlope-v0)

    kwargs = dict(env_kwargs)
    if max_episode_steps is not None:
        kwargs["max_episode_steps"] = max_episode_steps
    return gym.make(env_id, disable_env_checker=True, **kwargs)


class EnvCache:
    """Envs kept for reuse within one process, one per (env id, episode length, env kwargs).

    Building a task env compiles its MuJoCo model (≈ 15 ms); a reset with the episode's seed
    is all an episode needs (see the module docstring). Envs whose kwargs cannot be hashed are
    built fresh for each episode.

    Args:
        size: most envs kept (the oldest is closed beyond it), ≥ 1.
    """

    def __init__(self, size: int = 16) -> None:
        check_range("size", size, 1, 1024)
        self.size = int(size)
        self._envs: dict[tuple, gym.Env] = {}

    def get(self, env_id: str, max_episode_steps: int | None,
            env_kwargs: Mapping[str, Any]) -> tuple[gym.Env, bool]:
        """The env for these arguments and whether it is cached (False: close it after use)."""
        key = (env_id, max_episode_steps, tuple(sorted(env_kwargs.items())))
        try:
            env = self._envs.get(key)
        except TypeError:  # unhashable kwargs
            return _make_env(env_id, max_episode_steps, env_kwargs), False
        if env is None:
            env = _make_env(env_id, max_episode_steps, env_kwargs)
            if len(self._envs) >= self.size:
                self._envs.pop(next(iter(self._envs))).close()
            self._envs[key] = env
        return env, True

    def close(self) -> None:
        """Close every cached env."""
        for env in self._envs.values():
            env.close()
        self._envs.clear()


def _episode(policy: Any, env: gym.Env, seed: int) -> EpisodeResult:
    pol = make_policy(policy)
    obs, info = env.reset(seed=int(seed))
    pol.reset(env, int(seed))
    stats = EpisodeStats(env.unwrapped.control_dt)
    stats.start(info)
    total, steps, terminated, truncated = 0.0, 0, False, False
    while not (terminated or truncated):
        obs, reward, terminated, truncated, info = env.step(pol(obs))
        stats.update(info)
        total += float(reward)
        steps += 1
    success = bool(info.get("is_success", not stats.tipped))
    return EpisodeResult(seed=int(seed), episode_return=total, length=steps, success=success,
                         terminated=bool(terminated), metrics=stats.metrics())


def run_episode(policy: Any, env_id: str, seed: int, *, max_episode_steps: int | None = None,
                env_kwargs: Mapping[str, Any] | None = None,
                cache: EnvCache | None = None) -> EpisodeResult:
    """Run one episode of ``policy`` (anything :func:`make_policy` takes).

    Args:
        policy: the policy.
        env_id: the task.
        seed: the reset seed.
        max_episode_steps: override the id's episode length.
        env_kwargs: passed to ``gymnasium.make``.
        cache: reuse an env from this cache (None: a fresh env, closed after the episode);
            the result is the same.
    """
    kwargs = env_kwargs or {}
    if cache is None:
        env, keep = _make_env(env_id, max_episode_steps, kwargs), False
    else:
        env, keep = cache.get(env_id, max_episode_steps, kwargs)
    try:
        return _episode(policy, env, seed)
    finally:
        if not keep:
            env.close()


_WORKER_CACHE: list[EnvCache] = []
"""The env cache of a pool worker process (set by its initializer; empty in the parent). The
one piece of per-process state here: it lives as long as the worker and holds only envs."""


def _init_worker() -> None:
    _WORKER_CACHE.append(EnvCache())


def _run_unit(unit: tuple, cache: EnvCache | None = None) -> EpisodeResult:
    policy, env_id, seed, steps, kwargs = unit
    if cache is None and _WORKER_CACHE:
        cache = _WORKER_CACHE[0]
    return run_episode(policy, env_id, seed, max_episode_steps=steps, env_kwargs=kwargs,
                       cache=cache)


def unit_cost(unit: tuple) -> int:
    """Expected cost of a unit: its episode length, steps (the id's spec length unless
    overridden; unknown ids: 0). Used to start the longest episodes first."""
    _, env_id, _, steps, _ = unit
    if steps is not None:
        return int(steps)
    from wheelchair_env.tasks.specs import TASKS

    spec = TASKS.get(env_id)
    return spec.max_episode_steps if spec is not None else 0


def _check_picklable(units: Sequence[tuple]) -> None:
    """Refuse, before anything runs, a policy that cannot go to a worker process."""
    seen: set[int] = set()
    for policy, *_ in units:
        if isinstance(policy, str) or id(policy) in seen:
            continue
        seen.add(id(policy))
        try:
            ForkingPickler.dumps(policy)  # what the pool sends it with
        except Exception as e:  # PicklingError, AttributeError, TypeError (locals, lambdas)
            raise ConfigError("policy", policy, "a picklable policy for jobs > 1 (a baseline "
                              "name, a module-level function, an instance of an importable "
                              f"class), or jobs=1 ({type(e).__name__}: {e})") from None


def run_units(units: Sequence[tuple], jobs: int = 1) -> list[EpisodeResult]:
    """Run ``(policy, env_id, seed, max_episode_steps, env_kwargs)`` episodes; results in the
    order given.

    ``jobs > 1`` runs them in a pool of warm worker processes (:func:`scenarios.pool.
    process_pool`), longest first (:func:`unit_cost`), each worker pulling the next unit when
    it finishes one; every episode is seeded from its own seed, so the results equal
    ``jobs=1``. Policies must then be picklable.
    """
    check_int("jobs", jobs, 1, MAX_JOBS)
    if jobs == 1 or len(units) <= 1:
        from scenarios.blas_threads import blas_thread_limit

        cache = EnvCache()
        try:
            with blas_thread_limit(1):  # as in the pool's workers (scenarios.blas_threads)
                return [_run_unit(u, cache) for u in units]
        finally:
            cache.close()
    from scenarios.pool import process_pool

    _check_picklable(units)
    # Longest first; the sort is stable, so equal lengths keep the given order.
    order = sorted(range(len(units)), key=lambda i: -unit_cost(units[i]))
    out: list[EpisodeResult | None] = [None] * len(units)
    with process_pool(min(int(jobs), len(units)), initializer=_init_worker) as pool:
        futures = {pool.submit(_run_unit, units[i]): i for i in order}
        try:
            for f in as_completed(futures):
                out[futures[f]] = f.result()
        except BaseException:
            for f in futures:
                f.cancel()
            raise
    return out  # type: ignore[return-value]


def evaluate(policy: Any, env_id: str, episodes: int = 10, seed: int = 0, *,
             max_episode_steps: int | None = None, env_kwargs: Mapping[str, Any] | None = None,
             jobs: int = 1, name: str | None = None) -> EvaluationResult:
    """Evaluate ``policy`` on ``env_id`` over episodes with seeds ``seed, seed+1, ...``.

    Args:
        policy: a baseline name (``none``, ``conventional``, ``paper``, ``random``), a
            controller, an SB3-style model, an :class:`~scenarios.eval_policies.EvalPolicy` or
            any ``obs -> action`` callable (see :func:`~scenarios.eval_policies.make_policy`).
        env_id: a registered id (the six tasks, or ``WheelchairSlope-v0``).
        episodes: number of episodes (≥ 1).
        seed: seed of the first episode (≥ 0).
        max_episode_steps: override the id's episode length (e.g. for quick tests).
        env_kwargs: passed to ``gymnasium.make`` (e.g. ``{"reset_noise_scale": 0}``).
        jobs: worker processes (1: in this process).
        name: label in the results (default: :func:`~scenarios.eval_policies.policy_name`).

    Returns:
        The per-episode results; ``.summary()`` gives return mean ± std, success and tip
        rates and the mean metrics (rider work, roll-back, drift ...).
    """
    check_int("episodes", episodes, 1, MAX_EPISODES)
    check_int("seed", seed, 0, MAX_SEED - int(episodes) + 1)  # episode i uses seed + i
    check_int("jobs", jobs, 1, MAX_JOBS)
    if max_episode_steps is not None:
        check_int("max_episode_steps", max_episode_steps, 1, MAX_EPISODE_STEPS)
    if name is not None and not isinstance(name, str):
        raise ConfigError("name", name, "a string or None")
    kwargs = dict(env_kwargs or {})
    units = [(policy, env_id, int(seed) + i, max_episode_steps, kwargs)
             for i in range(int(episodes))]
    eps = run_units(units, jobs)
    return EvaluationResult(env_id=env_id, policy=name or policy_name(policy), seed=int(seed),
                            episodes=tuple(eps))


def fmt_mean_std(mean: float, std: float) -> str:
    """``"12.3 ± 0.4"`` (3 significant digits for |mean| < 100)."""
    if not math.isfinite(mean):
        return "n/a"
    return f"{mean:.3g} ± {std:.2g}" if abs(mean) < 100 else f"{mean:.0f} ± {std:.0f}"


__all__ = ["EPISODE_METRICS", "SUMMARY_METRICS", "EnvCache", "EpisodeResult", "EvaluationResult",
           "evaluate", "fmt_mean_std", "run_episode", "run_units", "unit_cost"]
