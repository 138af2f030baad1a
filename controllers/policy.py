"""Use any :class:`~controllers.base.Controller` as a Gymnasium policy (one env or a batch)."""

from __future__ import annotations

from collections.abc import Callable, Mapping

import numpy as np

from controllers.base import Controller
from controllers.batch_math import as_chairs


def as_policy(controller: Controller, chair, dt: float
              ) -> Callable[[Mapping[str, np.ndarray]], np.ndarray]:
    """Reset ``controller`` and return ``policy(obs) -> action``.

    The action is the motor torque over each chair's peak torque (``chair.torque_to_action``),
    clipped to [−1, 1], float32 like the env's action space: (2,) for one chair, (N, 2) for a
    sequence of N chairs (observations with the batch axis, as a vector env gives them).

    Args:
        controller: any controller.
        chair: the env's ChairSummary (``env.unwrapped.chair``), or a sequence of N.
        dt: control period, s.
    """
    controller.reset(chair, dt)
    chairs, batched = as_chairs(chair)
    scale = np.array([[c.torque_to_action(1.0)] for c in chairs])  # (N, 1), 1/N·m
    if not batched:
        scale = scale[0]

    def policy(observation: Mapping[str, np.ndarray]) -> np.ndarray:
        action = controller.act(observation) * scale
        return np.minimum(np.maximum(action, -1.0), 1.0).astype(np.float32)

    return policy
