"""Benchmark: env steps per second and the ratio of ``env.step`` to bare ``mujoco.mj_step``.

Same model, the same physics steps (1 kHz control = 1 physics step per env step), all sensors
and noise on, the default push. Each repeat resets the env with the same seed (so every repeat
is the same run), warms it up (the chair rolling, casters aligned), times ``--steps`` env
steps, then replays the controls that run applied on bare ``mj_step`` from the same start
state (``benchmarks/bare_replay.py``: the replay is checked to end where the env did). Printed:
the ratio of the fastest env run to the fastest replay, and the median of the per-repeat
ratios. Gymnasium's InvertedPendulum-v5 spends
about 2.1× its bare physics time per step at ``frame_skip=1``
(``benchmarks/gymnasium_reference.py``).

Run: ``python -m benchmarks.env_step [--steps N] [--repeats R] [--terrain NAME] [--seed S]``.

Wall-clock times on a shared machine are noisy (min over repeats helps). Instruction counts are
repeatable under load: run a script that resets, warms up and then steps N times under
``PYTHONHASHSEED=0 valgrind --tool=callgrind`` for N = 0 and N = 20000 in separate processes and
divide the difference by N; ``callgrind_annotate --inclusive=yes`` gives ``mj_step1`` and
``mj_step2``'s own share.
"""

from __future__ import annotations

import argparse
import statistics
import time

import mujoco
import numpy as np

from benchmarks.bare_replay import record_controls, replay_seconds, snapshot
from wheelchair_env.env import WheelchairEnv

WARM_UP_STEPS = 200
"""Env steps before timing: the chair rolling under the default push, casters aligned."""


def _start(env: WheelchairEnv, seed: int, action: np.ndarray) -> mujoco.MjData:
    """Reset with ``seed``, warm up, and return a copy of the state timing starts from."""
    env.reset(seed=seed)
    for _ in range(WARM_UP_STEPS):
        env.step(action)
    return snapshot(env.model, env.data)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--steps", type=int, default=5000)
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--terrain", default="flat")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    env = WheelchairEnv(terrain=args.terrain)
    action = np.array([0.1, 0.1])
    env_times, bare_times = [], []
    for _ in range(args.repeats):
        _start(env, args.seed, action)
        step = env.step
        t0 = time.perf_counter()
        for _ in range(args.steps):
            step(action)
        env_times.append((time.perf_counter() - t0) / args.steps)
        start = _start(env, args.seed, action)  # the same run again, its controls recorded
        controls = record_controls(env.data, lambda: env.step(action), args.steps)
        bare = replay_seconds(env.model, start, controls, env.n_substeps, env.data.qpos)
        bare_times.append(bare / args.steps)
    t_env, t_bare = min(env_times), min(bare_times)
    median = statistics.median(e / b for e, b in zip(env_times, bare_times, strict=True))
    print(f"terrain {args.terrain}: env.step {t_env * 1e6:.1f} µs "
          f"({1.0 / t_env:,.0f} steps/s), bare mj_step {t_bare * 1e6:.1f} µs on the same steps")
    print(f"ratio env.step / mj_step = {t_env / t_bare:.2f} (fastest of {args.repeats}), "
          f"median of paired ratios {median:.2f}")


if __name__ == "__main__":
    main()
