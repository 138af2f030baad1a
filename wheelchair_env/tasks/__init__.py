"""Benchmark tasks: six registered Gymnasium ids on the wheelchair env (Oh, Hata, Hori 2005).

Registration only: importing this package imports no MuJoCo (string entry points); the env
classes live in :mod:`wheelchair_env.tasks.envs`.

>>> import gymnasium as gym
>>> from wheelchair_env.tasks import register_tasks
>>> register_tasks()
>>> env = gym.make("WheelchairHillClimb-v0", max_episode_steps=1000)
"""

from __future__ import annotations

from gymnasium.envs.registration import register, registry

from wheelchair_env.tasks.specs import TASK_IDS, TASKS, TaskSpec, get_task

_ENTRY_POINTS = {
    "WheelchairTipOver-v0": "TipOverEnv",
    "WheelchairHillClimb-v0": "HillClimbEnv",
    "WheelchairHoldOnHill-v0": "HoldOnHillEnv",
    "WheelchairDescent-v0": "DescentEnv",
    "WheelchairCrossSlope-v0": "CrossSlopeEnv",
    "WheelchairCourse-v0": "CourseEnv",
}


def register_tasks() -> tuple[str, ...]:
    """Register every task id with Gymnasium (idempotent); returns the ids.

    Each id gets ``max_episode_steps`` from its spec (``TaskSpec.episode_s`` at 1 kHz) and a
    ``vector_entry_point`` (``gym.make_vec(id, num_envs=N, vectorization_mode=
    "vector_entry_point")``: a native vector env of N chairs).
    """
    for env_id in TASK_IDS:
        if env_id not in registry:
            register(
                id=env_id,
                entry_point=f"wheelchair_env.tasks.envs:{_ENTRY_POINTS[env_id]}",
                vector_entry_point=f"wheelchair_env.tasks.envs:{_ENTRY_POINTS[env_id]}Vector",
                max_episode_steps=TASKS[env_id].max_episode_steps,
            )
    return TASK_IDS


__all__ = ["TASKS", "TASK_IDS", "TaskSpec", "get_task", "register_tasks"]
