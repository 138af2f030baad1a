"""Benchmark: env steps per second and the ratio of ``env.step`` to bare ``mujoco.mj_step``.

Same model, same number of physics steps (1 kHz control = 1 physics step per env step), all
sensors and noise on, the default push. The bare loop steps a copy of the env's MjData from
the same state, so contacts and speeds are alike. Gymnasium's InvertedPendulum-v5 spends about
1.34× its bare physics time per step; the target here is at most 1.5×.

Run: ``python benchmarks/env_step.py [--steps N] [--repeats R]``.

Wall-clock times on a shared machine are noisy (min over repeats helps). Instruction counts are
repeatable under load: run a script that resets, warms up and then steps N times under
``PYTHONHASHSEED=0 valgrind --tool=callgrind`` for N = 0 and N = 20000 in separate processes and
divide the difference by N; ``callgrind_annotate --inclusive=yes`` gives ``mj_step``'s own share.
"""

from __future__ import annotations

import argparse
import time

import mujoco
import numpy as np

from wheelchair_env.env import WheelchairEnv


def _time_env(env: WheelchairEnv, steps: int) -> float:
    action = np.array([0.1, 0.1])
    step = env.step
    start = time.perf_counter()
    for _ in range(steps):
        step(action)
    return time.perf_counter() - start


def _time_bare(model: mujoco.MjModel, data: mujoco.MjData, steps: int) -> float:
    data.ctrl[:2] = 0.1
    start = time.perf_counter()
    for _ in range(steps):
        mujoco.mj_step(model, data)
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--steps", type=int, default=5000)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--terrain", default="flat")
    args = parser.parse_args()
    env = WheelchairEnv(terrain=args.terrain)
    env_times, bare_times = [], []
    for r in range(args.repeats):
        env.reset(seed=r)
        for _ in range(200):  # warm up, casters aligned, chair rolling
            env.step(np.array([0.1, 0.1]))
        snapshot = mujoco.MjData(env.model)
        mujoco.mj_copyData(snapshot, env.model, env.data)
        env_times.append(_time_env(env, args.steps))
        bare_times.append(_time_bare(env.model, snapshot, args.steps))
    t_env = min(env_times) / args.steps
    t_bare = min(bare_times) / args.steps
    print(f"terrain {args.terrain}: env.step {t_env * 1e6:.1f} µs "
          f"({1.0 / t_env:,.0f} steps/s), bare mj_step {t_bare * 1e6:.1f} µs")
    print(f"ratio env.step / mj_step = {t_env / t_bare:.2f}  (target ≤ 1.5)")


if __name__ == "__main__":
    main()
