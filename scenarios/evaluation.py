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

Episodes of one policy on one task run in lockstep batches (``batch_size``, default
:data:`DEFAULT_BATCH_SIZE`) in the task's native vector env
(``gym.make_vec(..., vectorization_mode="vector_entry_point")``), for every policy that can act
on a batch (the baselines, controllers, deterministic SB3 models:
:func:`~scenarios.eval_policies.batchable`); an episode that ends drops out of its batch. Env i
of a vector env seeded with the episode's seed runs, bit for bit, as the single env reset with
it, and the batched policies give each row what they would give it alone, so the results do
not depend on the batch size either (tested). Other policies run one episode at a time in the
single env. Batches run in warm worker processes (``jobs``,
:func:`scenarios.pool.process_pool`), longest first.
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

from scenarios.eval_policies import batchable, make_policy, policy_name
from wheelchair_core.errors import ConfigError, check_int, check_range
from wheelchair_env.tasks.episode_stats import EPISODE_METRICS, EpisodeStats

MAX_SEED = 2**63 - 1
"""Largest episode seed: numpy's SeedSequence takes any non-negative integer; this keeps every
seed in a signed 64-bit column of ``episodes.csv``."""
MAX_JOBS = 256
"""Most worker processes: far beyond the cores of any machine this runs on, a typo guard."""
MAX_EPISODES = 10**6
"""Most episodes per (task, policy): far beyond any useful evaluation, a guard against typos."""
DEFAULT_BATCH_SIZE = 16
"""Episodes stepped in lockstep per batch: large enough that the per-step work of the env and
the controllers is shared by many chairs, small enough that ``bench``'s 5 episodes per
(task, policy) and a pool of two workers still get several batches each."""
MAX_BATCH_SIZE = 4096
"""Largest batch: a guard against typos (a batch's chairs are all in memory)."""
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


def _make_vector_env(env_id: str, max_episode_steps: int | None,
                     env_kwargs: Mapping[str, Any], num_envs: int) -> gym.vector.VectorEnv:
    from wheelchair_env.tasks import register_tasks

    register_tasks()
    import wheelchair_env  # noqa: F401  (registers WheelchairSlope-v0)

    kwargs = dict(env_kwargs)
    if max_episode_steps is not None:
        kwargs["max_episode_steps"] = max_episode_steps
    return gym.make_vec(env_id, num_envs=num_envs, vectorization_mode="vector_entry_point",
                        **kwargs)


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
            env_kwargs: Mapping[str, Any], num_envs: int | None = None) -> tuple[Any, bool]:
        """The env for these arguments and whether it is cached (False: close it after use):
        the single env for ``num_envs`` None, else the native vector env of that many."""
        key = (env_id, max_episode_steps, tuple(sorted(env_kwargs.items())), num_envs)
        make = (_make_env if num_envs is None
                else lambda *a: _make_vector_env(*a, num_envs=num_envs))
        try:
            env = self._envs.get(key)
        except TypeError:  # unhashable kwargs
            return make(env_id, max_episode_steps, env_kwargs), False
        if env is None:
            env = make(env_id, max_episode_steps, env_kwargs)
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


def _batch_episodes(policy: Any, vec: gym.vector.VectorEnv, seeds: Sequence[int]
                    ) -> list[EpisodeResult]:
    """Run one episode per env of ``vec`` (env i reset with ``seeds[i]``) in lockstep with
    the batchable ``policy``; an env whose episode ended is no longer counted (the vector
    env restarts it, and what it does then is ignored)."""
    pol = make_policy(policy)
    seeds = [int(s) for s in seeds]
    n = len(seeds)
    obs, info = vec.reset(seed=seeds)
    pol.reset_batch(vec, seeds)
    stats = EpisodeStats(vec.unwrapped.control_dt, n)
    stats.start(info)
    total = np.zeros(n)
    length = np.zeros(n, dtype=np.int64)
    success = np.zeros(n, dtype=bool)
    terminated = np.zeros(n, dtype=bool)
    active = np.ones(n, dtype=bool)
    while active.any():
        obs, reward, term, trunc, info = vec.step(pol(obs))
        stats.update(info, active)
        total = np.where(active, total + reward, total)
        length += active
        done = active & (term | trunc)
        if done.any():
            ok = (np.asarray(info["is_success"], dtype=bool) if "is_success" in info
                  else ~stats.tipped)
            success[done] = ok[done]
            terminated[done] = term[done]
            active &= ~done
    return [EpisodeResult(seed=seeds[i], episode_return=float(total[i]), length=int(length[i]),
                          success=bool(success[i]), terminated=bool(terminated[i]),
                          metrics=stats.metrics(i)) for i in range(n)]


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


def _run_batch(units: Sequence[tuple], cache: EnvCache | None = None) -> list[EpisodeResult]:
    """Run units that share (policy, env id, episode length, env kwargs): in one vector env
    when there are several (the policy is then batchable), else one episode alone."""
    if cache is None and _WORKER_CACHE:
        cache = _WORKER_CACHE[0]
    policy, env_id, _, steps, kwargs = units[0]
    if len(units) == 1:
        seed = units[0][2]
        return [run_episode(policy, env_id, seed, max_episode_steps=steps, env_kwargs=kwargs,
                            cache=cache)]
    seeds = [u[2] for u in units]
    if cache is None:
        vec, keep = _make_vector_env(env_id, steps, kwargs, len(units)), False
    else:
        vec, keep = cache.get(env_id, steps, kwargs, len(units))
    try:
        return _batch_episodes(policy, vec, seeds)
    finally:
        if not keep:
            vec.close()


def plan_batches(units: Sequence[tuple], batch_size: int) -> list[list[int]]:
    """Indices of ``units`` in batches: runs of consecutive units with the same policy (the
    same object or name), env id, episode length and env kwargs, at most ``batch_size`` each,
    when the policy is batchable (:func:`~scenarios.eval_policies.batchable`); every other
    unit alone."""
    batches: list[list[int]] = []
    can: dict[int, bool] = {}
    for i, (policy, env_id, _, steps, kwargs) in enumerate(units):
        ok = can.get(id(policy))
        if ok is None:
            ok = can[id(policy)] = batchable(make_policy(policy))
        if batches and ok and len(batches[-1]) < batch_size:
            p, e, _, st, kw = units[batches[-1][0]]
            if (p is policy or (isinstance(p, str) and p == policy)) and e == env_id \
                    and st == steps and kw == kwargs:
                batches[-1].append(i)
                continue
        batches.append([i])
    return batches


def batch_cost(units: Sequence[tuple]) -> int:
    """Expected cost of a batch: its episode length times its episodes, steps."""
    return unit_cost(units[0]) * len(units)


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


def run_units(units: Sequence[tuple], jobs: int = 1,
              batch_size: int = DEFAULT_BATCH_SIZE) -> list[EpisodeResult]:
    """Run ``(policy, env_id, seed, max_episode_steps, env_kwargs)`` episodes; results in the
    order given.

    Episodes run in lockstep batches of at most ``batch_size`` (:func:`plan_batches`). ``jobs >
    1`` runs the batches in a pool of warm worker processes (:func:`scenarios.pool.
    process_pool`), longest first (:func:`batch_cost`), each worker pulling the next batch
    when it finishes one; every episode is seeded from its own seed, so the results equal
    ``jobs=1`` and any ``batch_size``. Policies must then be picklable.
    """
    check_int("jobs", jobs, 1, MAX_JOBS)
    check_int("batch_size", batch_size, 1, MAX_BATCH_SIZE)
    index = plan_batches(units, int(batch_size))
    batches = [[units[i] for i in b] for b in index]
    out: list[EpisodeResult | None] = [None] * len(units)
    if jobs == 1 or len(batches) <= 1:
        from scenarios.blas_threads import blas_thread_limit

        cache = EnvCache()
        try:
            with blas_thread_limit(1):  # as in the pool's workers (scenarios.blas_threads)
                for b, idx in zip(batches, index, strict=True):
                    for i, r in zip(idx, _run_batch(b, cache), strict=True):
                        out[i] = r
        finally:
            cache.close()
        return out  # type: ignore[return-value]
    from scenarios.pool import process_pool

    _check_picklable(units)
    # Longest first; the sort is stable, so equal costs keep the given order.
    order = sorted(range(len(batches)), key=lambda j: -batch_cost(batches[j]))
    with process_pool(min(int(jobs), len(batches)), initializer=_init_worker) as pool:
        futures = {pool.submit(_run_batch, batches[j]): j for j in order}
        try:
            for f in as_completed(futures):
                for i, r in zip(index[futures[f]], f.result(), strict=True):
                    out[i] = r
        except BaseException:
            for f in futures:
                f.cancel()
            raise
    return out  # type: ignore[return-value]


def evaluate(policy: Any, env_id: str, episodes: int = 10, seed: int = 0, *,
             max_episode_steps: int | None = None, env_kwargs: Mapping[str, Any] | None = None,
             jobs: int = 1, name: str | None = None,
             batch_size: int = DEFAULT_BATCH_SIZE) -> EvaluationResult:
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
        batch_size: episodes stepped in lockstep per batch (1-4096); the results do not
            depend on it.

    Returns:
        The per-episode results; ``.summary()`` gives return mean ± std, success and tip
        rates and the mean metrics (rider work, roll-back, drift ...).
    """
    check_int("episodes", episodes, 1, MAX_EPISODES)
    check_int("seed", seed, 0, MAX_SEED - int(episodes) + 1)  # episode i uses seed + i
    check_int("jobs", jobs, 1, MAX_JOBS)
    check_int("batch_size", batch_size, 1, MAX_BATCH_SIZE)
    if max_episode_steps is not None:
        check_int("max_episode_steps", max_episode_steps, 1, MAX_EPISODE_STEPS)
    if name is not None and not isinstance(name, str):
        raise ConfigError("name", name, "a string or None")
    kwargs = dict(env_kwargs or {})
    units = [(policy, env_id, int(seed) + i, max_episode_steps, kwargs)
             for i in range(int(episodes))]
    eps = run_units(units, jobs, batch_size)
    return EvaluationResult(env_id=env_id, policy=name or policy_name(policy), seed=int(seed),
                            episodes=tuple(eps))


def fmt_mean_std(mean: float, std: float) -> str:
    """``"12.3 ± 0.4"`` (3 significant digits for |mean| < 100)."""
    if not math.isfinite(mean):
        return "n/a"
    return f"{mean:.3g} ± {std:.2g}" if abs(mean) < 100 else f"{mean:.0f} ± {std:.0f}"


__all__ = ["DEFAULT_BATCH_SIZE", "EPISODE_METRICS", "SUMMARY_METRICS", "EnvCache",
           "EpisodeResult", "EvaluationResult", "evaluate", "fmt_mean_std", "plan_batches",
           "run_episode", "run_units", "unit_cost"]
