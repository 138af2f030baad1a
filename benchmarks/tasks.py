"""Benchmark: steps per second of each task (single env) and ``bench`` wall time, 1 vs 2 jobs.

Part 1 steps each task through ``gymnasium.make`` (TimeLimit/OrderEnforcing/PassiveEnvChecker
wrappers included, as users run it) with motors off, and the ``paper`` controller's cost on top.
Part 2 times ``scenarios.bench_command.bench`` (all tasks × the given policies) with ``--jobs 1``
and ``--jobs 2``; whole episodes run in worker processes, so the target on 2 free cores is a
speed-up ≥ 1.8×. Part 3 times ``AsyncVectorEnv`` per step against the single env: its
inter-process traffic costs more than one 1 kHz step, so vectorisation is for API compatibility
and processes running whole episodes are for speed.

Run from the repository root: ``python benchmarks/tasks.py [--steps N] [--episodes N]
[--bench-steps N]`` (or ``python -m benchmarks.tasks``).
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np

from scenarios.bench_command import bench
from scenarios.eval_policies import make_policy
from wheelchair_env.tasks import TASK_IDS, register_tasks


def steps_per_second(env_id: str, steps: int, policy: str | None) -> float:
    """Env steps per second over ``steps`` steps (reset excluded), optionally with a policy."""
    env = gym.make(env_id, max_episode_steps=steps + 1)
    obs, _ = env.reset(seed=0)
    pol = None
    if policy is not None:
        pol = make_policy(policy)
        pol.reset(env, 0)
    zero = np.zeros(2, np.float32)
    start = time.perf_counter()
    for _ in range(steps):
        obs, _, terminated, _, _ = env.step(zero if pol is None else pol(obs))
        if terminated:
            obs, _ = env.reset(seed=0)
    return steps / (time.perf_counter() - start)


def async_step_cost(env_id: str, steps: int) -> tuple[float, float]:
    """(single-env, 2-env AsyncVectorEnv) seconds per step of one env."""
    single = 1.0 / steps_per_second(env_id, steps, None)
    venv = gym.make_vec(env_id, num_envs=2, vectorization_mode="async",
                        max_episode_steps=steps + 1)
    venv.reset(seed=0)
    act = np.zeros((2, 2), np.float32)
    start = time.perf_counter()
    for _ in range(steps):
        venv.step(act)
    per_step = (time.perf_counter() - start) / steps
    venv.close()
    return single, per_step


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--steps", type=int, default=5000, help="steps per task (part 1)")
    parser.add_argument("--episodes", type=int, default=2, help="bench episodes (part 2)")
    parser.add_argument("--bench-steps", type=int, default=3000,
                        help="max steps per bench episode (part 2)")
    parser.add_argument("--policies", nargs="+", default=["none", "paper"])
    args = parser.parse_args()
    register_tasks()

    print("| task | steps/s, motors off | steps/s, paper controller |")
    print("|---|---|---|")
    for env_id in TASK_IDS:
        bare = steps_per_second(env_id, args.steps, None)
        paper = steps_per_second(env_id, args.steps, "paper")
        print(f"| {env_id} | {bare:,.0f} | {paper:,.0f} |")

    walls = {}
    for jobs in (1, 2):
        start = time.perf_counter()
        bench(TASK_IDS, args.policies, args.episodes, 0, jobs, args.bench_steps)
        walls[jobs] = time.perf_counter() - start
    n = len(TASK_IDS) * len(args.policies) * args.episodes
    print(f"\nbench, {n} episodes of ≤ {args.bench_steps} steps: --jobs 1 {walls[1]:.1f} s, "
          f"--jobs 2 {walls[2]:.1f} s, speed-up {walls[1] / walls[2]:.2f}×")

    single, vec = async_step_cost(TASK_IDS[1], 2000)
    print(f"AsyncVectorEnv(2) {vec * 1e3:.3f} ms per step (both envs) vs single env "
          f"{single * 1e3:.3f} ms: IPC overhead ≈ {(vec - single) * 1e3:.3f} ms per step")


if __name__ == "__main__":
    main()
