"""Cost of the controllers against bare physics (issue 3, "Speed").

Prints, per control period at 1 kHz: bare ``mujoco.mj_step`` (n_substeps calls), one ``act()``
of each controller, and the closed loop (``env.step`` + paper controller as a policy), each also
as a ratio to bare physics. Target: closed loop ≤ 2× bare physics.

Run: ``.venv/bin/python benchmarks/controllers.py``
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

# This file is named like the package it measures: run as a script, its own folder would come
# first on sys.path and shadow ``controllers``. Put the repository root there instead.
sys.path[0] = str(Path(__file__).resolve().parents[1])

import gymnasium as gym  # noqa: E402
import mujoco  # noqa: E402

import wheelchair_env  # noqa: E402, F401
from controllers import as_policy, make_controller  # noqa: E402

N = 5000


def _per_call(fn, n: int = N) -> float:
    t0 = time.perf_counter()
    for _ in range(n):
        fn()
    return (time.perf_counter() - t0) / n


def main() -> None:
    env = gym.make("WheelchairSlope-v0", terrain="flat", push="default", control_hz=1000.0)
    u = env.unwrapped
    obs, _ = env.reset(seed=0)
    model, data = u.model, u.data
    nsub = u.n_substeps
    bare = _per_call(lambda: mujoco.mj_step(model, data, nstep=nsub))
    print(f"bare mj_step × {nsub} per 1 ms period: {bare * 1e6:8.1f} µs  (1.00×)")

    for name, params in (("none", {}), ("conventional", {}), ("paper", {}),
                         ("paper", {"mode": "time_varying"})):
        ctrl = make_controller(name, u.chair, u.control_dt, **params)
        ctrl.act(obs)
        t = _per_call(lambda c=ctrl: c.act(obs))
        label = name + (" (filterpy)" if params else "")
        print(f"act() {label:22s}: {t * 1e6:8.1f} µs  ({t / bare:5.2f}×)")

    for label, params in (("env.step alone", None), ("env + paper", {}),
                          ("env + paper (filterpy)", {"mode": "time_varying"})):
        obs, _ = env.reset(seed=0)
        if params is None:
            def loop():
                env.step((0.0, 0.0))
        else:
            policy = as_policy(make_controller("paper", **params), u.chair, u.control_dt)
            state = {"obs": obs}

            def loop(policy=policy, state=state):
                state["obs"], *_ = env.step(policy(state["obs"]))
        t = _per_call(loop, 3000)
        print(f"{label:28s}: {t * 1e6:8.1f} µs  ({t / bare:5.2f}×)")
    env.close()


if __name__ == "__main__":
    main()
