"""The closed loop (vector env + paper controller) per chair against bare ``mj_step``.

Prints, for batches of N = 1, 16 and 64 chairs on flat ground with the default push strokes
and all sensor noise on: the cost of one closed-loop step per chair (``vec.step`` of the
native vector env plus ``act`` of one batched paper controller), the bare physics of the very
same physics steps per chair, and their ratio; then the single env (``gym.make``, a batch of
one) with an unbatched controller the same way. Targets: ≤ 1.3x at N = 64; at N = 1 at most
4x.

Bare physics: each timed run is done a second time from ``reset(seed=0)`` with a fresh
controller (the same run, bit for bit: each chair of a batch gives the numbers of a batch of
one), that time with every chair's ``data.ctrl`` recorded after each step; bare ``mj_step``
then replays each chair's controls from a copy of its start state
(``benchmarks/bare_replay.py``, checked to end where the env did), chair after chair. The
ratio therefore divides by the same work, whatever the state-dependent cost of a step.

Timing: the minimum over ``--repeats`` runs (other processes only ever add time), and the
median of the per-run ratios.

Run: ``python -m benchmarks.closed_loop [--steps N] [--repeats R] [--sizes 1 16 64]``
"""

from __future__ import annotations

import argparse
import statistics
import time

import gymnasium as gym
import mujoco
import numpy as np

import wheelchair_env  # noqa: F401  (registers the ids)
from benchmarks.bare_replay import replay_seconds, snapshot
from controllers import as_policy, make_controller


def _closed_loop(vec, steps: int, record: bool) -> tuple[float, list[np.ndarray] | None,
                                                         list[mujoco.MjData] | None]:
    """(seconds of ``steps`` closed-loop steps from ``reset(seed=0)``; per chair its
    recorded controls (steps, nu) and start state, when ``record``)."""
    obs, _ = vec.reset(seed=0)
    policy = as_policy(make_controller("paper"), vec.unwrapped.chairs,
                       vec.unwrapped.control_dt)
    starts = [snapshot(m, d) for m, d in zip(vec.unwrapped.models, vec.unwrapped.datas,
                                              strict=True)] if record else None
    controls = [np.empty((steps, d.ctrl.size)) for d in vec.unwrapped.datas] if record \
        else None
    datas = vec.unwrapped.datas
    step = vec.step
    t0 = time.perf_counter()
    for k in range(steps):
        obs, _, terminated, truncated, _ = step(policy(obs))
        if controls is not None:
            for i, d in enumerate(datas):
                controls[i][k] = d.ctrl
    seconds = time.perf_counter() - t0
    if np.any(terminated | truncated):
        raise RuntimeError("an episode ended during the benchmark: the run would reset")
    return seconds, controls, starts


def _bare(vec, controls, starts) -> float:
    """Seconds of bare ``mj_step`` over every chair's recorded controls."""
    u = vec.unwrapped
    return sum(replay_seconds(m, s, c, u.n_substeps, d.qpos)
               for m, s, c, d in zip(u.models, starts, controls, u.datas, strict=True))


def measure(n: int, steps: int, repeats: int) -> tuple[float, float, float]:
    """(closed loop s, bare s, median ratio) per chair-step at batch size ``n``."""
    vec = gym.make_vec("WheelchairSlope-v0", num_envs=n, vectorization_mode="vector_entry_point")
    loop, bare = [], []
    for _ in range(repeats):
        t, _, _ = _closed_loop(vec, steps, record=False)
        _, controls, starts = _closed_loop(vec, steps, record=True)
        loop.append(t / (steps * n))
        bare.append(_bare(vec, controls, starts) / (steps * n))
    vec.close()
    median = statistics.median(a / b for a, b in zip(loop, bare, strict=True))
    return min(loop), min(bare), median


def measure_single(steps: int, repeats: int) -> tuple[float, float, float]:
    """(closed loop s, bare s, median ratio) per step of ``gym.make``'s single env."""
    env = gym.make("WheelchairSlope-v0")
    u = env.unwrapped
    loop, bare = [], []
    for _ in range(repeats):
        times = []
        for record in (False, True):
            obs, _ = env.reset(seed=0)
            policy = as_policy(make_controller("paper"), u.chair, u.control_dt)
            start = snapshot(u.model, u.data)
            controls = np.empty((steps, u.data.ctrl.size))
            t0 = time.perf_counter()
            for k in range(steps):
                obs, *_ = env.step(policy(obs))
                if record:
                    controls[k] = u.data.ctrl
            times.append(time.perf_counter() - t0)
        loop.append(times[0] / steps)
        bare.append(replay_seconds(u.model, start, controls, u.n_substeps, u.data.qpos) / steps)
    env.close()
    median = statistics.median(a / b for a, b in zip(loop, bare, strict=True))
    return min(loop), min(bare), median


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=1000, help="control steps per run")
    parser.add_argument("--repeats", type=int, default=3, help="runs (minimum kept)")
    parser.add_argument("--sizes", type=int, nargs="+", default=[1, 16, 64])
    args = parser.parse_args()
    print(f"{'closed loop, paper controller':40s} {'per chair':>10s} {'bare':>9s} "
          f"{'ratio':>6s} {'median':>7s}")
    for n in args.sizes:
        t, b, med = measure(n, args.steps, args.repeats)
        print(f"{f'vector env, N = {n}':40s} {t * 1e6:8.1f}µs {b * 1e6:7.1f}µs "
              f"{t / b:6.2f} {med:6.2f}x")
    t, b, med = measure_single(args.steps, args.repeats)
    print(f"{'single env (gym.make), unbatched ctrl':40s} {t * 1e6:8.1f}µs {b * 1e6:7.1f}µs "
          f"{t / b:6.2f} {med:6.2f}x")
    print("per chair = one control step of one chair; bare = the same physics steps, bare "
          "mj_step")


if __name__ == "__main__":
    main()
