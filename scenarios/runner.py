"""Run one scenario: env + controller loop → :class:`RunResult` (time series + metrics).

The loop keeps everything a recorder or a figure needs in preallocated arrays (one row per
control step): the ground truth from ``info``, the controller's record (``ctrl_*``) and the
observation (``obs_*``). Body poses for the 3-D view are sampled only when asked for
(``body_every``), so a plain run pays nothing for them. Nothing here imports rerun.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from scenarios.metrics import REGION_CODES, START_KEYS, compute_metrics
from scenarios.scenario import Scenario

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


def make_env(scenario: Scenario):
    """The env of ``scenario`` (raises ConfigError, e.g. for a slope the chair cannot stand on).
    """
    from wheelchair_env.env import WheelchairEnv

    return WheelchairEnv(**scenario.env_kwargs())


def run_scenario(scenario: Scenario, params: dict | None = None, *, body_every: int = 0,
                 env=None) -> RunResult:
    """Simulate ``scenario`` for its duration (or until the chair tips or physics fails).

    Args:
        scenario: what to run.
        params: the ``--set`` values that made it (recorded in the metrics), name → value.
        body_every: sample body poses every this many control steps (0: none).
        env: an env already built from ``scenario`` (the CLI builds one to validate first).
    """
    env = make_env(scenario) if env is None else env
    u = env.unwrapped
    dt = u.control_dt
    ch = u.chair
    obs, info = env.reset(seed=scenario.seed)
    start = {k: float(info[k]) for k in START_KEYS}  # metrics count from here, not from step 1
    ctrl = scenario.make_controller(ch, dt)
    scale = ch.torque_to_action(1.0)
    n = max(1, round(scenario.duration_s / dt))
    s = _allocate(n)
    codes = REGION_CODES
    bodies = _BodySampler(u, n, body_every) if body_every > 0 else None
    error = None
    i = 0
    torque = ctrl.act(obs)
    for i in range(n):
        action = np.clip(torque * scale, -1.0, 1.0)
        obs, _, terminated, _, info = env.step(action)
        # The controller reads this step's observation now (its torque is for the next
        # period), so row i holds its estimates of the same instant as the truth, time_s.
        torque = ctrl.act(obs)
        rec = ctrl.record
        s["time_s"][i] = info["time_s"]
        for k in TRUTH_KEYS:
            s[k][i] = info[k]
        s["region"][i] = codes[info["region"]]
        s["tipped"][i] = info["tipped"]
        s["casters_on_ground"][i] = info["casters_on_ground"]
        for k in CTRL_KEYS:
            s["ctrl_" + k][i] = getattr(rec, k)
        s["ctrl_region"][i] = codes[rec.region]
        for k in OBS_KEYS:
            s["obs_" + k][i] = obs[k]
        if bodies is not None and "physics_error" not in info:  # not MuJoCo's reset pose
            bodies.sample(i, info["time_s"])
        if terminated:
            error = info.get("physics_error")
            break
    # A step that ended on a MuJoCo warning describes the pose MuJoCo reset the simulation
    # to, not the failed state: the series ends at the last valid step (one row kept when
    # the very first step failed, so that every series has a row).
    end = i if error is not None and i > 0 else i + 1
    series = {k: v[:end] for k, v in s.items()}
    chair = ChairInfo(ch.k_rad_s, ch.theta_tip_rad, ch.wheel_radius_m, ch.peak_motor_torque_nm,
                      ch.wheel_axis_inertia_kgm2, ch.wheel_axis_damping_nms)
    metrics = {"scenario": scenario.name, "controller": scenario.controller,
               "params": dict(params or {}), "seed": scenario.seed}
    metrics.update(compute_metrics(series, dt, ch.k_rad_s, scenario.climb_distance_m, error,
                                   scenario.controller, start))
    result = RunResult(scenario, dt, chair, series, metrics, start=start)
    if bodies is not None:
        from scenarios.geometry import model_shapes

        result.bodies, result.body_time_s = bodies.finish()
        result.geoms = model_shapes(u.model)
    env.close()
    return result


def _allocate(n: int) -> dict[str, np.ndarray]:
    s: dict[str, np.ndarray] = {"time_s": np.zeros(n)}
    for table, prefix, fill in ((TRUTH_KEYS, "", 0.0), (CTRL_KEYS, "ctrl_", math.nan),
                                (OBS_KEYS, "obs_", math.nan)):
        for k, w in table.items():
            s[prefix + k] = np.full((n, w) if w > 1 else n, fill)
    s["region"] = np.full(n, -1, dtype=np.int8)
    s["ctrl_region"] = np.full(n, -1, dtype=np.int8)
    s["tipped"] = np.zeros(n, dtype=bool)
    s["casters_on_ground"] = np.zeros(n, dtype=bool)
    return s


class _BodySampler:
    """Copies ``data.xpos``/``data.xquat`` of every body every ``every`` steps."""

    def __init__(self, env, n: int, every: int) -> None:
        self.data = env.data
        model = env.model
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
