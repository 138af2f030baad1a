"""Run scenarios: a batch of chairs + controllers stepped in lockstep → :class:`RunResult`
(time series + metrics) per run.

:func:`run_scenarios` puts every run in one :class:`~wheelchair_env.batch.ChairBatch`; runs
with the same controller spec share one batched controller; a run that ends drops out. Chair i
of a batch computes exactly what it would alone, so a run's result never depends on the
others; :func:`run_scenario` is the batch of one.

The loop keeps everything a recorder or a figure needs in preallocated arrays (one row per
control step): the ground truth from ``info``, the controller's record (``ctrl_*``) and the
observation (``obs_*``). Body poses for the 3-D view are sampled only when asked for
(``body_every``), so a plain run pays nothing for them. Nothing here imports rerun.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import mujoco
import numpy as np
from gymnasium.utils.seeding import np_random

from scenarios.metrics import REGION_CODES, START_KEYS, compute_metrics
from scenarios.scenario import Scenario
from wheelchair_core.errors import ConfigError, check_int
from wheelchair_env.batch import ChairBatch, ChairSetup
from wheelchair_env.tasks.episode_stats import EpisodeStats

#: Truth keys copied from ``info`` every step, and their width (1 = scalar).
TRUTH_KEYS: dict[str, int] = {
    "pitch_rad": 1, "pitch_rate_rad_s": 1, "phi_rad": 1, "roll_rad": 1, "heading_rad": 1,
    "wheel_speed_rad_s": 2, "forward_speed_m_s": 1, "distance_m": 1, "lateral_deviation_m": 1,
    "slope_rad": 1, "push_torque_nm": 2, "motor_torque_nm": 2, "rider_power_w": 1,
}
#: Controller-record fields (``ControllerRecord``) copied as ``ctrl_<name>``.
CTRL_KEYS: dict[str, int] = {
    "theta_p": 1, "omega_p": 1, "omega_f": 1, "d_p": 1, "d_f": 1, "d_wheels": 2, "phi": 1,
    "alpha": 1, "torque_assist": 2, "torque_gravity": 2, "torque_lateral": 2,
    "torque_total": 2,
}
#: Observation keys copied as ``obs_<name>``.
OBS_KEYS: dict[str, int] = {"encoder": 2, "gyro": 3, "accelerometer": 3, "pushrim_torque": 2}


@dataclass(frozen=True)
class ChairInfo:
    """The chair numbers a recorder or figure needs (from ``env.unwrapped.chair``).

    Attributes:
        k_rad_s: separatrix slope k, 1/s.
        theta_tip_rad: θtip, rad.
        wheel_radius_m: R, m.
        peak_motor_torque_nm: per-wheel motor limit, N·m.
        wheel_axis_inertia_kgm2: Jf, kg·m².
        wheel_axis_damping_nms: Bf, N·m·s/rad.
    """

    k_rad_s: float
    theta_tip_rad: float
    wheel_radius_m: float
    peak_motor_torque_nm: float
    wheel_axis_inertia_kgm2: float
    wheel_axis_damping_nms: float


@dataclass
class RunResult:
    """What one run produced.

    Attributes:
        scenario: the scenario as run (after ``--set`` changes).
        dt: control period, s.
        chair: :class:`ChairInfo`.
        series: arrays of length n (one per control step), row i at ``time_s`` = (i+1)·dt,
            after step i: the truth keys of :data:`TRUTH_KEYS` (``motor_torque_nm`` and
            ``push_torque_nm`` are what was applied over the period that ended then),
            ``region`` (codes of ``metrics.REGION_CODES``), ``tipped``,
            ``casters_on_ground``, ``obs_*`` (the observation of that instant), ``ctrl_*`` and
            ``ctrl_region`` (the controller's record after reading that observation: its
            estimates of the same instant, and the torques it commands for the next period).
        metrics: :func:`scenarios.metrics.compute_metrics` plus ``scenario``, ``controller``,
            ``params`` and ``seed``.
        bodies: body name → (positions (m, 3) m, quaternions (m, 4) wxyz), sampled at
            ``body_time_s``; empty unless asked for.
        body_time_s: (m,) sample times of ``bodies``, s.
        geoms: static shapes of the chair and terrain for a 3-D view (see
            :func:`scenarios.geometry.model_shapes`); empty unless bodies were asked for.
        start: the reset's :data:`~scenarios.metrics.START_KEYS` (distance, m; sideways
            position, m; heading, rad): the pose the metrics count from.
    """

    scenario: Scenario
    dt: float
    chair: ChairInfo
    series: dict[str, np.ndarray]
    metrics: dict[str, Any]
    bodies: dict[str, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)
    body_time_s: np.ndarray = field(default_factory=lambda: np.zeros(0))
    geoms: list = field(default_factory=list)
    start: dict[str, float] = field(default_factory=dict)


RunHook = Callable[[ChairBatch, int, np.ndarray], object]
"""``hook(batch, i, stepped)``: called once after the reset with ``i = -1`` and no chair
stepped, then after each lockstep step ``i`` (0-based) with the (N,) bool mask of the chairs
that took it (their ``data.ctrl`` then holds that step's controls)."""


@dataclass
class _Group:
    """The runs that share one controller spec (name + parameters): one batched controller."""

    index: np.ndarray  # (g,) batch indices, ascending
    whole: bool  # the group is the whole batch (no gather needed)
    controller: Any

    def act(self, obs: Mapping[str, np.ndarray], torque: np.ndarray) -> None:
        """Write the controller's (g, 2) N·m for the group's observation into ``torque``."""
        if self.whole:
            torque[:] = self.controller.act(obs)
        else:
            torque[self.index] = self.controller.act({k: v[self.index] for k, v in obs.items()})


def _spec(scenario: Scenario) -> tuple[str, str]:
    """What makes two runs' controllers the same: the name and the parameters."""
    return scenario.controller, repr(sorted(scenario.controller_params.items()))


def make_batch(scenarios: Sequence[Scenario]) -> ChairBatch:
    """The :class:`~wheelchair_env.batch.ChairBatch` of ``scenarios``, one chair each.

    Raises:
        ConfigError: a part of a scenario is bad, or a chair cannot stand on its terrain (the
            field is prefixed ``chairs[i].`` when there are several scenarios).
    """
    return ChairBatch([ChairSetup(**s.env_kwargs()) for s in scenarios])


def run_scenarios(scenarios: Sequence[Scenario], params_list: Sequence[dict | None] | None = None,
                  body_every: int = 0, *, on_step: RunHook | None = None) -> list[RunResult]:
    """Simulate every scenario for its duration (or until its chair tips or physics fails),
    all in one :class:`~wheelchair_env.batch.ChairBatch` stepped in lockstep.

    Run i is seeded with its scenario's seed, as ``gym.Env.reset(seed=...)`` seeds
    (``gymnasium.utils.seeding.np_random``). Runs whose controller spec (name and parameters)
    is the same share one batched controller. A run that ends drops out of the batch (it is
    no longer stepped); chair i of a batch computes exactly what it computes alone, so every
    result equals, bit for bit, :func:`run_scenario` of its scenario.

    Args:
        scenarios: what to run (one control rate: the env default).
        params_list: per scenario the ``--set`` values that made it (recorded in the
            metrics), name → value, or None; None for all.
        body_every: sample body poses every this many control steps (0: none), integer ≥ 0.
        on_step: a :data:`RunHook` (benchmarks record the controls with it; tests inject
            faults).

    Returns:
        One :class:`RunResult` per scenario, in order.

    Raises:
        ConfigError: a bad scenario part or ``body_every``; raised before any step.
    """
    scenarios = list(scenarios)
    if not scenarios:
        return []
    params = [None] * len(scenarios) if params_list is None else list(params_list)
    if len(params) != len(scenarios):
        raise ConfigError("params_list", f"{len(params)} entries",
                          f"one per scenario ({len(scenarios)})")
    body_every = check_int("body_every", body_every, 0, 10**9)
    batch = make_batch(scenarios)
    n_runs = batch.n
    dt = batch.control_dt
    summaries = [ph.summary for ph in batch.physics]
    obs, info = batch.reset(range(n_runs), [np_random(s.seed)[0] for s in scenarios])
    # metrics count from the reset pose, not from step 1
    starts = [{k: float(info[k][j]) for k in START_KEYS} for j in range(n_runs)]
    episode = EpisodeStats(dt, n_runs)  # the metrics every episode has, streamed
    episode.start(info)
    specs: dict[tuple[str, str], list[int]] = {}
    for j, s in enumerate(scenarios):
        specs.setdefault(_spec(s), []).append(j)
    groups = [_Group(np.array(idx), len(idx) == n_runs,
                     scenarios[idx[0]].make_controller([summaries[j] for j in idx], dt))
              for idx in specs.values()]
    scale = np.array([[ch.torque_to_action(1.0)] for ch in summaries])  # N·m → action
    steps = np.array([max(1, round(s.duration_s / dt)) for s in scenarios])
    s = _allocate(int(steps.max()), n_runs)
    bodies = [_BodySampler(batch.models[j], batch.datas[j], int(steps[j]), body_every)
              if body_every > 0 else None for j in range(n_runs)]
    active = np.ones(n_runs, dtype=bool)
    ends = np.zeros(n_runs, dtype=np.int64)
    errors: list[str | None] = [None] * n_runs
    torque = np.zeros((n_runs, 2))
    for g in groups:
        g.act(obs, torque)
    if on_step is not None:
        on_step(batch, -1, np.zeros(n_runs, dtype=bool))
    i = 0
    while active.any():
        stepped = active.copy()
        action = np.clip(torque * scale, -1.0, 1.0)
        obs, _, terminated, _, info = batch.step(action, stepped)
        # The controllers read this step's observation now (their torque is for the next
        # period), so row i holds their estimates of the same instant as the truth, time_s.
        for g in groups:
            if stepped[g.index].any():
                g.act(obs, torque)
                _store_record(s, i, g)
        _store_step(s, i, info, obs)
        failed = info["physics_error"]
        # a failed step's info is MuJoCo's reset pose: not part of the run's series
        episode.update(info, stepped & (failed == ""))
        for j in np.flatnonzero(stepped).tolist():
            error = failed[j] or None
            if bodies[j] is not None and error is None:  # not MuJoCo's reset pose
                bodies[j].sample(i, float(info["time_s"][j]))
            if terminated[j] or i + 1 >= steps[j]:
                active[j] = False
                errors[j] = error
                # A step that ended on a MuJoCo warning describes the pose MuJoCo reset the
                # simulation to, not the failed state: the series ends at the last valid step
                # (one row kept when the very first step failed, so every series has a row).
                ends[j] = i if error is not None and i > 0 else i + 1
        if on_step is not None:
            on_step(batch, i, stepped)
        i += 1
    results = []
    for j, scenario in enumerate(scenarios):
        series = {k: v[:ends[j], j].copy() for k, v in s.items()}
        ch = summaries[j]
        chair = ChairInfo(ch.k_rad_s, ch.theta_tip_rad, ch.wheel_radius_m,
                          ch.peak_motor_torque_nm, ch.wheel_axis_inertia_kgm2,
                          ch.wheel_axis_damping_nms)
        metrics = {"scenario": scenario.name, "controller": scenario.controller,
                   "params": dict(params[j] or {}), "seed": scenario.seed}
        metrics.update(compute_metrics(series, dt, ch.k_rad_s, scenario.climb_distance_m,
                                       errors[j], scenario.controller, starts[j],
                                       episode.metrics(j)))
        result = RunResult(scenario, dt, chair, series, metrics, start=starts[j])
        if bodies[j] is not None:
            from scenarios.geometry import model_shapes

            result.bodies, result.body_time_s = bodies[j].finish()
            result.geoms = model_shapes(batch.models[j])
        results.append(result)
    return results


def run_scenario(scenario: Scenario, params: dict | None = None, *, body_every: int = 0,
                 on_step: RunHook | None = None) -> RunResult:
    """Simulate ``scenario`` for its duration (or until the chair tips or physics fails):
    :func:`run_scenarios` of this one scenario.

    Args:
        scenario: what to run.
        params: the ``--set`` values that made it (recorded in the metrics), name → value.
        body_every: sample body poses every this many control steps (0: none).
        on_step: a :data:`RunHook`.

    Raises:
        ConfigError: a bad part, e.g. a slope the chair cannot stand on; before any step.
    """
    return run_scenarios([scenario], [params], body_every, on_step=on_step)[0]


def _region_codes(region: np.ndarray) -> np.ndarray:
    """(n,) codes of :data:`~scenarios.metrics.REGION_CODES` for (n,) region names."""
    codes = np.full(region.shape, REGION_CODES[""], dtype=np.int8)
    for name in ("A", "B", "C"):
        codes[region == name] = REGION_CODES[name]
    return codes


def _store_step(s: dict[str, np.ndarray], i: int, info: Mapping[str, np.ndarray],
                obs: Mapping[str, np.ndarray]) -> None:
    """Row ``i`` of every run from the batch's ``info`` and observation (a finished run's
    stale row is written too and cut off later)."""
    s["time_s"][i] = info["time_s"]
    for k in TRUTH_KEYS:
        s[k][i] = info[k]
    s["region"][i] = _region_codes(info["region"])
    s["tipped"][i] = info["tipped"]
    s["casters_on_ground"][i] = info["casters_on_ground"]
    for k in OBS_KEYS:
        s["obs_" + k][i] = obs[k]


def _store_record(s: dict[str, np.ndarray], i: int, g: _Group) -> None:
    """Row ``i`` of the group's runs from its controller's record."""
    rec = g.controller.record
    rows = slice(None) if g.whole else g.index
    for k in CTRL_KEYS:
        s["ctrl_" + k][i, rows] = getattr(rec, k)
    s["ctrl_region"][i, rows] = _region_codes(np.asarray(rec.region))


def _allocate(n: int, runs: int) -> dict[str, np.ndarray]:
    """The series of ``runs`` runs of at most ``n`` steps: arrays (n, runs[, width])."""
    s: dict[str, np.ndarray] = {"time_s": np.zeros((n, runs))}
    for table, prefix, fill in ((TRUTH_KEYS, "", 0.0), (CTRL_KEYS, "ctrl_", math.nan),
                                (OBS_KEYS, "obs_", math.nan)):
        for k, w in table.items():
            s[prefix + k] = np.full((n, runs, w) if w > 1 else (n, runs), fill)
    s["region"] = np.full((n, runs), -1, dtype=np.int8)
    s["ctrl_region"] = np.full((n, runs), -1, dtype=np.int8)
    s["tipped"] = np.zeros((n, runs), dtype=bool)
    s["casters_on_ground"] = np.zeros((n, runs), dtype=bool)
    return s


class _BodySampler:
    """Copies ``data.xpos``/``data.xquat`` of every body every ``every`` steps."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, n: int, every: int) -> None:
        self.data = data
        self.names = [model.body(b).name for b in range(1, model.nbody)]
        m = (n + every - 1) // every
        self.every = every
        self.pos = np.zeros((m, model.nbody - 1, 3))
        self.quat = np.zeros((m, model.nbody - 1, 4))
        self.t = np.zeros(m)
        self.count = 0
    def sample(self, i: int, t: float) -> None:
        if i % self.every:
            return
        c = self.count
        self.pos[c] = self.data.xpos[1:]
        self.quat[c] = self.data.xquat[1:]
        self.t[c] = t
        self.count = c + 1

    def finish(self) -> tuple[dict[str, tuple[np.ndarray, np.ndarray]], np.ndarray]:
        c = self.count
        out = {name: (self.pos[:c, j].copy(), self.quat[:c, j].copy())
               for j, name in enumerate(self.names)}
        return out, self.t[:c].copy()
