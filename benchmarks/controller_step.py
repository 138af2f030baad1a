"""Cost of the controllers against bare physics, per control period at 1 kHz.

Prints bare ``mujoco.mj_step`` on the run's own physics steps, one ``act()`` of each named
controller, the closed loop (``env.step`` + the paper controller as a policy, through
``gym.make``'s wrappers and unwrapped), each as a ratio to bare physics, and batched
``act()`` per call and per chair at N = ``--sizes`` (µs). How it measures:
``benchmarks/README.md``, "How the scripts measure".

Run: ``python -m benchmarks.controller_step [--steps N] [--repeats R] [--sizes 1 16 64 256]``
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable

import gymnasium as gym
import numpy as np

from benchmarks.bare_replay import record_controls, replay_seconds, snapshot
from controllers import as_policy, make_controller


def _per_call(fn, n: int, repeats: int) -> float:
    """Seconds per call: the minimum over ``repeats`` batches of ``n`` calls."""
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        best = min(best, (time.perf_counter() - t0) / n)
    return best


def _loop(env: gym.Env, stepper, policy: Callable | None) -> Callable[[], None]:
    """One closed-loop step of ``stepper`` (the env or its unwrapped env) from reset(seed=0)."""
    state = {"obs": env.reset(seed=0)[0]}
    step = stepper.step
    if policy is None:
        zero = np.zeros(2)

        def loop() -> None:
            step(zero)
    else:
        def loop() -> None:
            state["obs"], *_ = step(policy(state["obs"]))
    return loop


def _paper_policy(u, **params) -> Callable:
    """The paper controller as a policy for the unwrapped env ``u``."""
    return as_policy(make_controller("paper", **params), u.chair, u.control_dt)


def _run(env: gym.Env, stepper, make_policy: Callable[[], Callable] | None, steps: int,
         repeats: int) -> tuple[float, float, float]:
    """(env step, s; bare step on the same physics, s; median of the paired ratios)."""
    u = env.unwrapped
    env_times, bare_times = [], []
    for _ in range(repeats):
        loop = _loop(env, stepper, make_policy() if make_policy else None)
        t0 = time.perf_counter()
        for _ in range(steps):
            loop()
        env_times.append((time.perf_counter() - t0) / steps)
        loop = _loop(env, stepper, make_policy() if make_policy else None)
        start = snapshot(u.model, u.data)
        controls = record_controls(u.data, loop, steps)
        bare = replay_seconds(u.model, start, controls, u.n_substeps, u.data.qpos)
        bare_times.append(bare / steps)
    median = statistics.median(e / b for e, b in zip(env_times, bare_times, strict=True))
    return min(env_times), min(bare_times), median


def _recorded_observations(u, steps: int) -> list[dict[str, np.ndarray]]:
    """``steps`` observations of the unwrapped env ``u`` under the paper controller."""
    policy = _paper_policy(u)
    obs, _ = u.reset(seed=0)
    out = []
    for _ in range(steps):
        obs, *_ = u.step(policy(obs))
        out.append({k: np.array(v, dtype=float) for k, v in obs.items()})
    return out


def batched_act(u, sizes, repeats: int, calls: int = 1000) -> None:
    """Print act() per call and per chair for batches of each size in ``sizes``."""
    recorded = _recorded_observations(u, calls + 37 * max(sizes) + 50)
    for name in ("none", "conventional", "paper"):
        for n in sizes:
            stream = [{k: np.stack([recorded[j + 37 * i][k] for i in range(n)]) for k in
                       recorded[0]} for j in range(calls + 50)]
            best = float("inf")
            for _ in range(repeats):
                act = make_controller(name, [u.chair] * n, u.control_dt).act
                for ob in stream[:50]:
                    act(ob)
                t0 = time.perf_counter()
                for ob in stream[50:]:
                    act(ob)
                best = min(best, (time.perf_counter() - t0) / calls)
            print(f"act() {name:12s} N = {n:4d}: {best * 1e6:8.1f} µs per call, "
                  f"{best * 1e6 / n:7.2f} µs per chair")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--steps", type=int, default=3000, help="env steps per run")
    parser.add_argument("--repeats", type=int, default=5, help="runs (minimum kept)")
    parser.add_argument("--sizes", type=int, nargs="+", default=[1, 16, 64, 256],
                        help="batch sizes for the batched act() lines")
    args = parser.parse_args()
    n, rep = args.steps, args.repeats
    slow = max(1, n // 5), max(1, rep // 2)  # filterpy: fewer steps are enough
    env = gym.make("WheelchairSlope-v0", terrain="flat", push="default", control_hz=1000.0)
    u = env.unwrapped

    rows = []
    for label, params, stepper in (
            ("env.step alone (gym.make wrappers)", None, env),
            ("env.step alone (unwrapped)", None, u),
            ("env + paper (gym.make wrappers)", {}, env),
            ("env + paper (unwrapped)", {}, u),
            ("env + paper (filterpy, wrappers)", {"mode": "time_varying"}, env)):
        make = None if params is None else lambda p=params: _paper_policy(u, **p)
        t, bare, median = _run(env, stepper, make, *(slow if "mode" in (params or {})
                                                      else (n, rep)))
        rows.append((label, t, bare, median))
    bare = rows[1][2]  # the env-alone run's bare step: act()'s denominator
    obs = u.step(np.zeros(2))[0]  # the env-alone runs' state, one step on
    print(f"{'bare mj_step (env-alone run)':36s}: {bare * 1e6:8.1f} µs  (1.00×)")
    for name, params in (("none", {}), ("conventional", {}), ("paper", {}),
                         ("paper", {"mode": "time_varying"})):
        ctrl = make_controller(name, **params)
        ctrl.reset(u.chair, u.control_dt)
        ctrl.act(obs)
        t = _per_call(lambda c=ctrl: c.act(obs), *((200, 10) if params else (1000, 20)))
        label = name + (" (filterpy)" if params else "")
        print(f"act() {label:30s}: {t * 1e6:8.1f} µs  ({t / bare:5.2f}×)")
    for label, t, bare_t, median in rows:
        print(f"{label:36s}: {t * 1e6:8.1f} µs  ({t / bare_t:5.2f}× its bare {bare_t * 1e6:.1f}"
              f" µs; median of paired ratios {median:.2f}×)")
    batched_act(u, args.sizes, rep)
    env.close()


if __name__ == "__main__":
    main()
