"""The env's step against bare ``mujoco.mj_step`` on the very same physics steps.

Prints, per env (``WheelchairEnv``, ``gym.make("WheelchairSlope-v0")``, ``ChairBatch`` and the
vector env at N = ``--sizes``): µs per step and per chair, bare µs per chair, the ratio of the
fastest run to the fastest replay and the median of the per-repeat ratios. How it measures:
``benchmarks/README.md``, "How the scripts measure".

Run: ``python -m benchmarks.env_step [--steps N] [--repeats R] [--terrain NAME] [--seed S]
[--sizes 1,16,64]``
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable

import gymnasium as gym
import mujoco
import numpy as np

from benchmarks.bare_replay import record_controls, replay_batch_seconds, replay_seconds, snapshot
from wheelchair_env.env import WheelchairEnv
from wheelchair_env.vector_env import WheelchairVectorEnv

ENV_ID = "WheelchairSlope-v0"

WARM_UP_STEPS = 200
"""Env steps before timing: the chair rolling under the default push, casters aligned."""

ACTION = 0.1
"""Hub-motor command of every step, fraction of the peak torque."""


def _single(terrain: str, seed: int, steps: int, registered: bool) -> tuple[float, float]:
    """(env s per step, bare s per step) of one repeat of the single env (``registered``:
    made by ``gym.make``, with its wrappers)."""
    env = (gym.make(ENV_ID, terrain=terrain) if registered
           else WheelchairEnv(terrain=terrain))
    core = env.unwrapped
    action = np.full(2, ACTION)

    def start() -> mujoco.MjData:
        env.reset(seed=seed)
        for _ in range(WARM_UP_STEPS):
            env.step(action)
        return snapshot(core.model, core.data)

    start()
    step = env.step
    t0 = time.perf_counter()
    for _ in range(steps):
        _, _, terminated, truncated, _ = step(action)
    elapsed = time.perf_counter() - t0
    if terminated or truncated:
        raise RuntimeError("the env ended during the timed steps")
    first = start()  # the same run again, its controls recorded
    controls = record_controls(core.data, lambda: env.step(action), steps)
    bare = replay_seconds(core.model, first, controls, core.n_substeps, core.data.qpos)
    return elapsed / steps, bare / steps


def _vector(n: int, terrain: str, seed: int, steps: int, core: bool) -> tuple[float, float]:
    """(s per step, bare s per step of the n chairs) of one repeat of the vector env, or of
    its batch core ``ChairBatch.step`` (``core``)."""
    venv = WheelchairVectorEnv(n, terrain=terrain)
    actions = np.full((n, 2), ACTION)
    datas = venv.datas

    def start() -> list[mujoco.MjData]:
        venv.reset(seed=seed)
        for _ in range(WARM_UP_STEPS):
            venv.step(actions)
        return [snapshot(m, d) for m, d in zip(venv.models, datas, strict=True)]

    start()
    step = venv.batch.step if core else venv.step
    ended = False
    t0 = time.perf_counter()
    for _ in range(steps):
        _, _, terminated, truncated, _ = step(actions)
        ended |= bool(terminated.any() or truncated.any())
    elapsed = time.perf_counter() - t0
    if ended:
        raise RuntimeError("an env ended during the timed steps (it would autoreset)")
    first = start()
    controls = np.empty((steps, n, datas[0].ctrl.size))
    for k in range(steps):
        venv.step(actions)
        controls[k] = [d.ctrl for d in datas]
    bare = replay_batch_seconds(venv.models, first, controls, venv.batch.n_substeps,
                                [d.qpos for d in datas])
    return elapsed / steps, bare / steps


def _report(label: str, n: int, run: Callable[[], tuple[float, float]], repeats: int) -> None:
    pairs = [run() for _ in range(repeats)]
    t_env = min(e for e, _ in pairs)
    t_bare = min(b for _, b in pairs)
    median = statistics.median(e / b for e, b in pairs)
    print(f"{label:>28}: {t_env * 1e6:8.1f} µs per step, {t_env / n * 1e6:6.1f} µs per chair; "
          f"bare mj_step {t_bare / n * 1e6:5.1f} µs per chair; ratio {t_env / t_bare:.2f} "
          f"(fastest of {repeats}), median of paired ratios {median:.2f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--steps", type=int, default=5000)
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--terrain", default="flat")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--sizes", default="1,16,64",
                        help="vector env sizes, comma-separated ('' for none)")
    args = parser.parse_args()
    sizes = [int(s) for s in args.sizes.split(",") if s.strip()]
    print(f"terrain {args.terrain}, {args.steps} steps (vector env: steps // N, at least 200)")
    for registered, label in ((False, "WheelchairEnv"), (True, f"gym.make({ENV_ID})")):
        _report(label, 1, lambda r=registered: _single(args.terrain, args.seed, args.steps, r),
                args.repeats)
    for core, label in ((True, "ChairBatch"), (False, "vector env")):
        for n in sizes:
            steps = max(200, args.steps // n)
            _report(f"{label} N = {n}", n,
                    lambda n=n, steps=steps, core=core: _vector(n, args.terrain, args.seed,
                                                                steps, core),
                    args.repeats)


if __name__ == "__main__":
    main()
