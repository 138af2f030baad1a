"""Closed loops of many chairs run as one batch, for the tests.

Independent runs (the seeds of a claim, the with/without pair of a comparison, the grid of a
sweep) are stepped in lockstep in one :class:`~wheelchair_env.batch.ChairBatch`, each group of
runs with the same controller configuration under one batched controller. Chair i of a batch
gives, to the bit, the numbers of a single env reset with the same seed and a controller of its
own (``tests/test_vector_env.py``, ``tests/test_controllers_batch.py``), so a test reads
exactly what it read when it ran its loops one after another, in a fraction of the time::

    half, three = run_batch([Loop("paper", {"beta": 0.5}), Loop("paper", {"beta": 3.0})], 2.0,
                            info=("phi_rad",))
    assert half.info["phi_rad"].max() > three.info["phi_rad"].max()
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from gymnasium.utils import seeding

from controllers import Controller, as_policy, make_controller
from wheelchair_core.chair_summary import ChairSummary
from wheelchair_env.batch import ChairBatch, ChairSetup


@dataclass(frozen=True)
class Loop:
    """One closed-loop run.

    Attributes:
        controller: a name for :func:`controllers.make_controller`, or a controller (loops that
            share one instance run under it as one batch).
        params: the named controller's parameters (ignored for an instance).
        setup: the chair, its terrain, rider, push and sensors.
        seed: the env seed (as ``env.reset(seed=seed)``).
        seconds: this run's length, s (None: the batch's).
    """

    controller: str | Controller = "paper"
    params: Mapping[str, Any] = field(default_factory=dict)
    setup: ChairSetup = field(default_factory=ChairSetup)
    seed: int = 0
    seconds: float | None = None


@dataclass
class Trace:
    """What one loop produced, one row per control step (row k: the ``info`` and observation
    after step k + 1, and the controller's record of the ``act`` that chose that step's action).

    Attributes:
        start: each recorded ``info`` key at the reset (the parked chair's, before step 1).
        info: each recorded ``info`` key, an array (steps, ...).
        record: each recorded :class:`~controllers.ControllerRecord` field, (steps, ...).
        obs: each recorded observation key, (steps, ...).
        terminated: whether the episode ended (tipped or a physics error); its last row is the
            step that ended it.
        chair: the chair summary the controller was reset with.
        dt: control period, s.
    """

    start: dict[str, np.ndarray]
    info: dict[str, np.ndarray]
    record: dict[str, np.ndarray]
    obs: dict[str, np.ndarray]
    terminated: bool
    chair: ChairSummary
    dt: float


def _groups(loops: Sequence[Loop]) -> list[tuple[Controller, list[int]]]:
    """The loops' controllers: one per instance, one per equal (name, params), with the indices
    of the loops each runs, in order of first appearance."""
    keys: list[Any] = []
    groups: list[tuple[Controller, list[int]]] = []
    for i, lp in enumerate(loops):
        key = lp.controller if isinstance(lp.controller, Controller) else (
            lp.controller, dict(lp.params))
        for j, k in enumerate(keys):
            if k is key or (not isinstance(key, Controller) and k == key):
                groups[j][1].append(i)
                break
        else:
            keys.append(key)
            ctrl = key if isinstance(key, Controller) else make_controller(key[0], **key[1])
            groups.append((ctrl, [i]))
    return groups


def run_batch(loops: Sequence[Loop], seconds: float | None, control_hz: float = 1000.0,
              info: Sequence[str] = (), record: Sequence[str] = (), obs: Sequence[str] = (),
              ) -> list[Trace]:
    """Run ``loops`` in lockstep, each until its length or its termination.

    Each controller is used as a policy (:func:`controllers.as_policy`: torque over peak,
    clipped, float32), as a single env's loop ``obs, *_ = env.step(policy(obs))`` does.

    Args:
        loops: the runs.
        seconds: the length of the loops that give none, s (None: every loop gives one).
        control_hz: control rate of the batch, Hz.
        info: the ``info`` keys to keep.
        record: the controller record fields to keep.
        obs: the observation keys to keep.

    Returns:
        One :class:`Trace` per loop, in order.
    """
    batch = ChairBatch([lp.setup for lp in loops], control_hz=control_hz)
    n, dt = batch.n, batch.control_dt
    steps = np.array([round((seconds if lp.seconds is None else lp.seconds) / dt)
                      for lp in loops])
    rngs = [seeding.np_random(lp.seed)[0] for lp in loops]
    observation, start = batch.reset(range(n), rngs)
    chairs = [ph.summary for ph in batch.physics]
    groups = [(ctrl, np.array(idx), as_policy(ctrl, [chairs[i] for i in idx], dt))
              for ctrl, idx in _groups(loops)]
    rows: dict[str, list[np.ndarray]] = {f"info.{k}": [] for k in info}
    rows.update({f"record.{k}": [] for k in record})
    rows.update({f"obs.{k}": [] for k in obs})
    records: dict[str, np.ndarray] = {}
    length = np.zeros(n, dtype=np.int64)  # rows of each loop
    running = steps > 0
    terminated = np.zeros(n, dtype=bool)
    action = np.zeros((n, 2), dtype=np.float32)
    while running.any():
        for ctrl, idx, policy in groups:
            action[idx] = policy({k: v[idx] for k, v in observation.items()})
            if record:
                rec = ctrl.record
                for k in record:
                    value = np.asarray(getattr(rec, k))
                    if k not in records:
                        records[k] = np.zeros((n, *value.shape[1:]), dtype=value.dtype)
                    records[k][idx] = value
        observation, _, term, _, step_info = batch.step(action, active=running)
        for k in info:
            rows[f"info.{k}"].append(step_info[k].copy())
        for k in record:
            rows[f"record.{k}"].append(records[k].copy())
        for k in obs:
            rows[f"obs.{k}"].append(observation[k].copy())
        length[running] += 1
        terminated |= term & running
        running &= ~term & (length < steps)
    stacked = {k: np.stack(v) if v else None for k, v in rows.items()}
    traces = []
    for i in range(n):
        def part(prefix: str, keys: Sequence[str], i: int = i) -> dict[str, np.ndarray]:
            return {k: np.ascontiguousarray(stacked[f"{prefix}.{k}"][:length[i], i])
                    for k in keys}
        traces.append(Trace({k: start[k][i] for k in info}, part("info", info),
                            part("record", record), part("obs", obs),
                            bool(terminated[i]), chairs[i], dt))
    return traces
