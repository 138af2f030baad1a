"""Steps per second of each task (single env) and ``bench`` wall time, 1 vs 2 jobs.

Part 1: steps/s of each task through ``gymnasium.make`` with motors off, and with the
``paper`` controller. Part 2: ``bench --jobs 1`` against ``--jobs 2`` on ``bench``'s default
workload (6 tasks × 4 baselines × 5 episodes), results checked identical, with the references
of :mod:`benchmarks.parallel_reference`, in alternating rounds (median kept). Part 3:
``AsyncVectorEnv`` per step against the single env. How it measures:
``benchmarks/README.md``, "How the scripts measure".

Run: ``python -m benchmarks.tasks [--steps N] [--episodes N] [--policies NAME ...]
[--bench-steps N] [--rounds N] [--skip-steps]`` (≈ 15 min on 2 idle cores).
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np

from scenarios.bench_command import DEFAULT_EPISODES, bench
from scenarios.eval_policies import BASELINES, make_policy
from scenarios.evaluation import run_units, unit_cost
from scenarios.pool import WARM_MODULES, start_method, warm_up
from wheelchair_env.tasks import TASK_IDS, register_tasks

try:  # python -m benchmarks.tasks (repository root on sys.path)
    from benchmarks.parallel_reference import alternating_rounds, hardware_line, same_work_ratio
except ImportError:  # python benchmarks/tasks.py (this folder on sys.path)
    from parallel_reference import alternating_rounds, hardware_line, same_work_ratio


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


def bench_speedup(policies: list[str], episodes: int, steps: int | None, rounds: int) -> None:
    """Part 2: ``bench`` with ``--jobs 1`` and ``--jobs 2`` on the same workload, in alternating
    rounds with the same-work reference (see ``benchmarks/sweep.py`` for why rounds)."""
    warm_up(WARM_MODULES)
    n = len(TASK_IDS) * len(policies) * episodes
    length = "full-length" if steps is None else f"≤ {steps} steps"
    print(f"start method for --jobs 2: {start_method()}; bench of {n} episodes ({length}) "
          "per round")
    # The same episodes as bench (task-major, then policy, then seed).
    units = [(p, t, i, steps, {}) for t in TASK_IDS for p in policies for i in range(episodes)]

    def run(jobs):  # repr: exact floats, and NaN equals NaN
        return repr(bench(TASK_IDS, policies, episodes, 0, jobs, steps))

    alternating_rounds("bench", run, 2, rounds,
                       lambda: same_work_ratio(lambda us: run_units(us, jobs=1), units,
                                               cost=unit_cost)[2])
    print(hardware_line())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--steps", type=int, default=5000, help="steps per task (part 1)")
    parser.add_argument("--episodes", type=int, default=DEFAULT_EPISODES,
                        help=f"bench episodes per task and policy (part 2; default "
                             f"{DEFAULT_EPISODES}, as bench)")
    parser.add_argument("--bench-steps", type=int, default=None,
                        help="max steps per bench episode (part 2; default: full length)")
    parser.add_argument("--policies", nargs="+", default=list(BASELINES),
                        help="bench policies (part 2; default: the four baselines, as bench)")
    parser.add_argument("--rounds", type=int, default=3,
                        help="alternating rounds of part 2 (median kept)")
    parser.add_argument("--skip-steps", action="store_true",
                        help="run part 2 only (the speed-up)")
    args = parser.parse_args()
    register_tasks()

    if not args.skip_steps:
        print("| task | steps/s, motors off | steps/s, paper controller |")
        print("|---|---|---|")
        for env_id in TASK_IDS:
            bare = steps_per_second(env_id, args.steps, None)
            paper = steps_per_second(env_id, args.steps, "paper")
            print(f"| {env_id} | {bare:,.0f} | {paper:,.0f} |")
        print()

    bench_speedup(args.policies, args.episodes, args.bench_steps, args.rounds)

    if not args.skip_steps:
        single, vec = async_step_cost(TASK_IDS[1], 2000)
        print(f"AsyncVectorEnv(2) {vec * 1e3:.3f} ms per step (both envs) vs single env "
              f"{single * 1e3:.3f} ms: IPC overhead ≈ {(vec - single) * 1e3:.3f} ms per step")


if __name__ == "__main__":
    main()
