"""Gymnasium's own MuJoCo envs measured the way ``benchmarks/env_step.py`` measures ours.

Issue 2's target (``env.step`` ≤ 1.5× bare ``mj_step``) cites Gymnasium's InvertedPendulum-v5
at about 1.34×. This script measures that reference next to this env, in one run and the same
way: the same physics steps, with the same zero controls, from a copy of the env's state, minimum
over repeats; an env that terminates (the pendulum falls within 23-47 steps at zero action) is
reset and only its live steps count. It prints each env's ratio and its Python cost per
``env.step`` in µs (env.step minus the bare physics), so the two can be compared on the same
machine.

Read the ratio with the physics it divides by: InvertedPendulum-v5 steps MuJoCo twice per
``env.step`` (``frame_skip`` = 2) and returns one 4-float array and a one-key ``info``; this
env steps once (1 kHz control) and returns four sensor arrays with noise, bias and
quantisation, the push model's torques and a 20-key ``info``. The line with ``frame_skip=1``
shows the same pendulum code against one physics step.

Needs Gymnasium's MuJoCo envs, which import ``imageio``:
``pip install "wheelchair-testbed[bench]"``.

Run: ``python -m benchmarks.gymnasium_reference [--steps N] [--repeats R]``
"""

from __future__ import annotations

import argparse
import sys
import time

import gymnasium as gym
import numpy as np

from benchmarks.bare_replay import record_controls, replay_seconds, snapshot
from wheelchair_env.env import WheelchairEnv

#: (label, env id, make kwargs): Gymnasium's reference envs, light to heavy.
REFERENCES: tuple[tuple[str, str, dict], ...] = (
    ("InvertedPendulum-v5", "InvertedPendulum-v5", {}),
    ("InvertedPendulum-v5, frame_skip=1", "InvertedPendulum-v5", {"frame_skip": 1}),
    ("HalfCheetah-v5", "HalfCheetah-v5", {}),
    ("Hopper-v5", "Hopper-v5", {}),
)


def _physics_steps(env) -> int:
    """MuJoCo steps per ``env.step``: Gymnasium's ``frame_skip``, this env's ``n_substeps``."""
    return int(getattr(env, "frame_skip", None) or env.n_substeps)


def _segments(env, steps: int, seed: int) -> tuple[float, float]:
    """(env.step s, bare physics s) summed over ``steps`` live steps.

    From each reset the env steps until it terminates (a zero action lets the pendulum fall
    within 23-47 steps and the hopper too; stepping a terminated env measures a state no user
    steps in) or the budget is used. The segment is then run again from the same seed with its
    controls recorded (this env's push varies them), and bare ``mj_step`` replays them from a
    copy of the reset's state (``benchmarks/bare_replay.py``, checked to end where the env
    did): the same physics steps. Resets and the recording run are not timed.
    """
    action = np.zeros(env.action_space.shape, dtype=env.action_space.dtype)
    n_phys = _physics_steps(env)
    step, model = env.step, env.model
    t_env = t_bare = 0.0
    done = 0
    while done < steps:
        env.reset(seed=seed + done)
        n = 0
        t0 = time.perf_counter()
        while n < steps - done:
            _, _, terminated, truncated, _ = step(action)
            n += 1
            if terminated or truncated:
                break
        t_env += time.perf_counter() - t0
        env.reset(seed=seed + done)
        start = snapshot(model, env.data)
        controls = record_controls(env.data, lambda: step(action), n)
        t_bare += replay_seconds(model, start, controls, n_phys, env.data.qpos)
        done += n
    return t_env, t_bare


def measure(env, steps: int, repeats: int) -> tuple[float, float]:
    """(env.step s, bare physics s) per env step: minimum over ``repeats`` batches of
    ``steps`` live steps (see :func:`_segments`)."""
    best_env = best_bare = float("inf")
    for r in range(repeats):
        t_env, t_bare = _segments(env, steps, seed=1000 * r)
        best_env = min(best_env, t_env / steps)
        best_bare = min(best_bare, t_bare / steps)
    return best_env, best_bare


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--steps", type=int, default=5000)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    try:
        import gymnasium.envs.mujoco  # noqa: F401  (needs imageio)
    except ImportError as exc:
        print(f"Gymnasium's MuJoCo envs do not import ({exc}); "
              "pip install 'wheelchair-testbed[bench]'", file=sys.stderr)
        return 2
    envs = [(label, gym.make(env_id, **kw).unwrapped) for label, env_id, kw in REFERENCES]
    envs.append(("WheelchairSlope-v0 (this env, flat, all noise on)", WheelchairEnv()))
    print(f"{'env':52s} {'phys/step':>9s} {'env.step':>9s} {'physics':>9s} {'Python':>9s} "
          f"{'ratio':>6s}")
    for label, env in envs:
        t_env, t_bare = measure(env, args.steps, args.repeats)
        print(f"{label:52s} {_physics_steps(env):9d} {t_env * 1e6:7.1f}µs {t_bare * 1e6:7.1f}µs "
              f"{(t_env - t_bare) * 1e6:7.1f}µs {t_env / t_bare:6.2f}")
        env.close()
    print("ratio = env.step / the same physics steps bare; Python = the difference, per env.step")
    return 0


if __name__ == "__main__":
    sys.exit(main())
