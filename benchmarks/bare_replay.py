"""Bare MuJoCo on the very physics steps an env run took: the benchmarks' denominator.

The cost of one ``mj_step`` depends on the state (contacts, rolling or at rest, casters
swivelling): on this chair it ranges from ≈ 14 to ≈ 27 µs. A ratio of ``env.step`` to bare
physics is only meaningful if the bare loop steps the *same* states. So a benchmark records the
controls of its env run (by running it a second time: the same seed gives the same run, bit for
bit) and :func:`replay_seconds` replays them on a copy of the start state with bare ``mj_step``;
:func:`replay_seconds` then checks that the replay ended where the env did, so the two really
took the same physics steps.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence

import mujoco
import numpy as np


def snapshot(model: mujoco.MjModel, data: mujoco.MjData) -> mujoco.MjData:
    """A copy of ``data``: the start state of a replay (the env goes on mutating its own)."""
    copy = mujoco.MjData(model)
    mujoco.mj_copyData(copy, model, data)
    return copy


def record_controls(data: mujoco.MjData, step: Callable[[], object], n: int) -> np.ndarray:
    """``data.ctrl`` after each of ``n`` calls of ``step`` (one env step each), (n, nu)."""
    out = np.empty((n, data.ctrl.size))
    for i in range(n):
        step()
        out[i] = data.ctrl
    return out


def replay_seconds(model: mujoco.MjModel, start: mujoco.MjData, controls: np.ndarray,
                   n_substeps: int, end_qpos: np.ndarray) -> float:
    """Seconds of bare ``mj_step`` (``n_substeps`` per row) over the replay of ``controls``
    from a copy of ``start``, the time of writing the controls subtracted.

    Raises:
        RuntimeError: the replay did not end at ``end_qpos`` (the env's final positions): it
            took other physics steps, and the ratio would compare different work.
    """
    data = snapshot(model, start)
    ctrl = data.ctrl
    rows = list(controls)
    step = mujoco.mj_step
    t0 = time.perf_counter()
    for row in rows:
        ctrl[:] = row
        step(model, data, n_substeps)
    total = time.perf_counter() - t0
    if not np.array_equal(data.qpos, end_qpos):
        raise RuntimeError("the bare replay left the env's trajectory "
                           f"(max |Δqpos| {np.max(np.abs(data.qpos - end_qpos)):.3g})")
    t0 = time.perf_counter()
    for row in rows:
        ctrl[:] = row
    return total - (time.perf_counter() - t0)


def replay_batch_seconds(models: Sequence[mujoco.MjModel], starts: Sequence[mujoco.MjData],
                         controls: np.ndarray, n_substeps: int,
                         end_qpos: Sequence[np.ndarray]) -> float:
    """Seconds of bare ``mj_step`` over the replay of a batch's ``controls`` (steps, N, nu):
    per control step, every chair in turn, as the batch steps them (``n_substeps`` each),
    from copies of ``starts``; the time of writing the controls subtracted.

    Raises:
        RuntimeError: a chair's replay did not end at its ``end_qpos``.
    """
    datas = [snapshot(m, d) for m, d in zip(models, starts, strict=True)]
    chairs = list(zip(models, datas, [d.ctrl for d in datas], strict=True))
    rows = [list(step) for step in controls]
    step = mujoco.mj_step
    t0 = time.perf_counter()
    for row in rows:
        for (model, data, ctrl), u in zip(chairs, row, strict=True):
            ctrl[:] = u
            step(model, data, n_substeps)
    total = time.perf_counter() - t0
    for i, (data, qpos) in enumerate(zip(datas, end_qpos, strict=True)):
        if not np.array_equal(data.qpos, qpos):
            raise RuntimeError(f"the bare replay of chair {i} left the batch's trajectory "
                               f"(max |Δqpos| {np.max(np.abs(data.qpos - qpos)):.3g})")
    t0 = time.perf_counter()
    for row in rows:
        for (_, _, ctrl), u in zip(chairs, row, strict=True):
            ctrl[:] = u
    return total - (time.perf_counter() - t0)
