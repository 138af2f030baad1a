"""Cost of the controllers against bare physics (issue 3, "Speed").

Prints, per control period at 1 kHz: bare ``mujoco.mj_step`` (n_substeps calls), one ``act()``
of each controller, and the closed loop (``env.step`` + paper controller as a policy), each also
as a ratio to bare physics. Targets (issue 3): act() of ``paper`` ≤ 5 µs, closed loop (env + full
controller) ≤ 2× bare physics.

The env is timed twice: through ``gym.make``'s wrappers (what a Gymnasium user calls) and
unwrapped (``env.unwrapped.step``: the env and the controller alone, the ratio issue 3 asks
for); the difference of the two lines is the wrappers' overhead per step.

Timing: the minimum over ``--repeats`` batches of ``--calls`` calls each (other processes on a
shared machine only ever add time, so the minimum is the best estimate of the cost itself).

Run: ``.venv/bin/python benchmarks/controller_step.py [--calls N] [--repeats R]``
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import mujoco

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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--calls", type=int, default=500, help="calls per batch")
    parser.add_argument("--repeats", type=int, default=30, help="batches (minimum kept)")
    args = parser.parse_args()
    n, rep = args.calls, args.repeats
    slow = max(1, n // 5), max(1, rep // 3)  # filterpy: fewer calls are enough
    env = gym.make("WheelchairSlope-v0", terrain="flat", push="default", control_hz=1000.0)
    u = env.unwrapped
    obs, _ = env.reset(seed=0)
    for _ in range(300):  # rolling, casters aligned: a typical state
        obs, *_ = env.step((0.1, 0.1))
    model, data = u.model, u.data
    nsub = u.n_substeps
    bare = _per_call(lambda: mujoco.mj_step(model, data, nstep=nsub), n, rep)
    print(f"{f'bare mj_step × {nsub} per 1 ms period':36s}: {bare * 1e6:8.1f} µs  (1.00×)")

    for name, params in (("none", {}), ("conventional", {}), ("paper", {}),
                         ("paper", {"mode": "time_varying"})):
        ctrl = make_controller(name, u.chair, u.control_dt, **params)
        ctrl.act(obs)
        t = _per_call(lambda c=ctrl: c.act(obs), *(slow if params else (n, rep)))
        label = name + (" (filterpy)" if params else "")
        print(f"act() {label:30s}: {t * 1e6:8.1f} µs  ({t / bare:5.2f}×)")

    for label, params, stepper in (
            ("env.step alone (gym.make wrappers)", None, env),
            ("env.step alone (unwrapped)", None, u),
            ("env + paper (gym.make wrappers)", {}, env),
            ("env + paper (unwrapped: issue 3)", {}, u),
            ("env + paper (filterpy, wrappers)", {"mode": "time_varying"}, env)):
        obs, _ = env.reset(seed=0)
        step = stepper.step
        if params is None:
            def loop(step=step):
                step((0.0, 0.0))
        else:
            policy = as_policy(make_controller("paper", **params), u.chair, u.control_dt)
            state = {"obs": obs}

            def loop(policy=policy, state=state, step=step):
                state["obs"], *_ = step(policy(state["obs"]))
        t = _per_call(loop, *(slow if params else (n, rep)))
        print(f"{label:36s}: {t * 1e6:8.1f} µs  ({t / bare:5.2f}×)")
    env.close()


if __name__ == "__main__":
    main()
