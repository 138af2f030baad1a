"""Use any :class:`~controllers.base.Controller` as a Gymnasium policy."""

from __future__ import annotations

from collections.abc import Callable, Mapping

import numpy as np

from controllers.base import Controller


def as_policy(controller: Controller, chair, dt: float
              ) -> Callable[[Mapping[str, np.ndarray]], np.ndarray]:
    """Reset ``controller`` and return ``policy(obs) -> action``.

    The action is the motor torque over the chair's peak torque (``chair.torque_to_action``),
    clipped to [−1, 1], float32 like the env's action space.

    Args:
        controller: any controller.
        chair: the env's ChairSummary (``env.unwrapped.chair``).
        dt: control period, s.
    """
    controller.reset(chair, dt)
    scale = chair.torque_to_action(1.0)
    torques = controller.torques  # Python floats: no float64 array built and read back
    array, f32 = np.array, np.float32

    def policy(observation: Mapping[str, np.ndarray]) -> np.ndarray:
        t0, t1 = torques(observation)
        a0, a1 = t0 * scale, t1 * scale
        a0 = 1.0 if a0 > 1.0 else (-1.0 if a0 < -1.0 else a0)
        a1 = 1.0 if a1 > 1.0 else (-1.0 if a1 < -1.0 else a1)
        return array((a0, a1), dtype=f32)

    return policy
