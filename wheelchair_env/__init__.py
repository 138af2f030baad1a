"""Gymnasium env of a power-assisted wheelchair on slopes; ``import wheelchair_env`` registers it.

Registration only: no MuJoCo import happens here. The pure pieces the controllers share with
the env live in ``wheelchair_core``.
"""

from __future__ import annotations

from gymnasium.envs.registration import register, registry

ENV_ID = "WheelchairSlope-v0"
CONTROL_HZ = 1000
EPISODE_SECONDS = 20

if ENV_ID not in registry:
    register(
        id=ENV_ID,
        entry_point="wheelchair_env.env:WheelchairEnv",
        vector_entry_point="wheelchair_env.vector_env:WheelchairVectorEnv",
        max_episode_steps=EPISODE_SECONDS * CONTROL_HZ,
    )

from wheelchair_env.tasks import TASK_IDS, register_tasks  # noqa: E402

register_tasks()

__all__ = ["ENV_ID", "TASK_IDS"]
