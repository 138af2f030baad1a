"""Scenario metrics, computed from the ground truth in ``info`` (SI units, ``None`` = n/a).

The episode metrics every run has, scenario or task episode (:data:`EPISODE_KEYS`: distance,
roll-back, rider and motor work, heading drift, tipped, simulated time), are defined once, in
:class:`wheelchair_env.tasks.episode_stats.EpisodeStats`: the runner streams them over its
batch and hands them to :func:`compute_metrics`, which computes only the scenario metrics from
the stored time series (and streams a stored series through ``EpisodeStats`` itself when it is
given none, e.g. for a scripted trajectory).

"Start" is the state the reset put the chair in (the reset's ``info``), not the first step:
the env settles the chair on its wheels at reset, so on a ramp the path coordinate does not start
at 0 (≈ −0.025 m up a 1:12 ramp, +0.027 m going down).

Every metric is a plain float/bool/str or ``None`` so that ``metrics.json`` and the sweep CSV
hold them directly. The definitions (signs as SPEC §2: pitch + nose-up, distance + forward;
those of :data:`EPISODE_KEYS` are ``EpisodeStats``', restated here):

============================== ==================================================================
name                           meaning
============================== ==================================================================
tipped                         the chair fell (env's ``tipped``: past θtip, or forwards), bool
tip_time_s                     time of the first tipped step, s; None if it did not tip
max_pitch_rad                  largest frame pitch θp from the horizon, rad
min_separatrix_margin_rad_s    min over the run of −k·φ − ωp (true φ, ωp), rad/s: the closest
                               approach to the separatrix ω = −kφ; < 0 once region C is entered
time_in_region_c_s             time spent in the dangerous region C, s
distance_m                     final distance along the path from the start pose (the reset's
                               ``info["distance_m"]``), m (− = rolled back)
climb_time_s                   time to travel ``climb_distance_m`` from the start along the
                               path, s; None when the scenario defines no climb distance or it
                               was not reached
rollback_m                     largest retreat from the furthest point reached so far (the start
                               counts as reached), m (≥ 0)
rider_work_j                   positive work of the rider's hand-rim torque, J
motor_work_j                   positive mechanical work of both hub motors, Σ max(0, τ·ω_rel), J
steady_motor_torque_nm         mean summed motor torque over the last quarter of the run, N·m,
                               + forward; None if the rider pushed then or the chair tipped
heading_drift_rad              final minus start heading (yaw), rad, + left (wrapped to ±π)
lateral_deviation_m            final minus start sideways position, m, + left
observer_pitch_rmse_rad        RMS of θ̂p − θp, rad; None without an observer
observer_speed_rmse_rad_s      RMS of ω̂f − ωf (ωf = mean ground-referenced wheel speed),
                               rad/s; None without an observer
simulated_s                    simulated time of the steps in the series, s (shorter when the
                               chair tipped or a step failed; the failed step not counted)
final_speed_m_s                forward speed at the end, m/s
max_alpha                      largest assistance ratio used; None for controller ``none``
physics_error                  the MuJoCo warning that ended the run, or None
============================== ==================================================================
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

METRIC_NAMES: tuple[str, ...] = (
    "tipped", "tip_time_s", "max_pitch_rad", "min_separatrix_margin_rad_s",
    "time_in_region_c_s", "distance_m", "climb_time_s", "rollback_m", "rider_work_j",
    "motor_work_j", "steady_motor_torque_nm", "heading_drift_rad", "lateral_deviation_m",
    "observer_pitch_rmse_rad", "observer_speed_rmse_rad_s", "simulated_s", "final_speed_m_s",
    "max_alpha", "physics_error",
)

STEADY_FRACTION = 0.25
"""Share of the run, at its end, over which ``steady_motor_torque_nm`` is averaged: on the
default hill the gravity compensator settles within (J+Jd)/(B+Bd) ≈ 0.36 s, so the last 2.5 s
of a 10 s run are steady."""

START_KEYS: tuple[str, ...] = ("distance_m", "lateral_deviation_m", "heading_rad")
"""The reset ``info`` keys the distance, sideways and heading metrics are measured from."""

REGION_CODES: Mapping[str, int] = {"A": 0, "B": 1, "C": 2, "": -1}
"""Integer codes of the phase-plane regions in the time series (−1: no estimate)."""

EPISODE_KEYS: tuple[str, ...] = ("distance_m", "rollback_m", "rider_work_j", "motor_work_j",
                                 "heading_drift_rad", "tipped", "simulated_s")
"""The metrics taken from :class:`~wheelchair_env.tasks.episode_stats.EpisodeStats`."""

_STREAMED = ("distance_m", "rider_power_w", "motor_torque_nm", "wheel_speed_rad_s",
             "pitch_rate_rad_s", "forward_speed_m_s", "heading_rad", "tipped")
"""The series keys :class:`EpisodeStats` reads."""


def stream_episode(series: Mapping[str, np.ndarray], dt: float,
                   start: Mapping[str, float] | None = None) -> dict[str, float | bool]:
    """:meth:`EpisodeStats.metrics` of a stored series: one update per row, from ``start``
    (the reset's ``info``: at least ``distance_m`` and ``heading_rad``; None: from 0).

    Args:
        series: a run's arrays (see :func:`compute_metrics`).
        dt: control period, s.
        start: the pose the metrics count from.
    """
    from wheelchair_env.tasks.episode_stats import EpisodeStats

    stats = EpisodeStats(dt)
    stats.start(None if start is None else {k: start[k] for k in ("distance_m", "heading_rad")})
    columns = [(k, series[k]) for k in _STREAMED]
    for i in range(len(series["time_s"])):
        stats.update({k: v[i] for k, v in columns})
    return stats.metrics()


def _f(x) -> float | None:
    x = float(x)
    return x if math.isfinite(x) else None


def _rmse(est: np.ndarray, truth: np.ndarray) -> float | None:
    ok = np.isfinite(est)
    if not ok.any():
        return None
    return float(np.sqrt(np.mean((est[ok] - truth[ok]) ** 2)))


def compute_metrics(series: Mapping[str, np.ndarray], dt: float, k_rad_s: float,
                    climb_distance_m: float | None = None,
                    physics_error: str | None = None,
                    controller: str = "",
                    start: Mapping[str, float] | None = None,
                    episode: Mapping[str, float | bool] | None = None) -> dict:
    """All of :data:`METRIC_NAMES`: :data:`EPISODE_KEYS` from ``episode``, the others from a
    run's time series (see ``scenarios.runner``).

    Args:
        series: the run's arrays (truth keys as in ``info``, ``ctrl_*`` from the controller
            record); at least one sample.
        dt: control period, s.
        k_rad_s: separatrix slope k of the chair, 1/s.
        climb_distance_m: distance that defines ``climb_time_s``, m, or None.
        physics_error: the env's ``physics_error``, if a run ended on one.
        controller: controller name (``none`` has no α).
        start: the reset's ``info`` (at least :data:`START_KEYS`): distance, sideways position
            and heading are measured from it. None: from path coordinate 0, sideways 0 and
            heading 0 (a scripted trajectory).
        episode: the run's :meth:`EpisodeStats.metrics
            <wheelchair_env.tasks.episode_stats.EpisodeStats.metrics>`, streamed over the
            valid steps of the series; None: streamed here (:func:`stream_episode`).
    """
    from wheelchair_core.phase_plane import separatrix_margin

    t = series["time_s"]
    n = len(t)
    ep = stream_episode(series, dt, start) if episode is None else episode
    tipped = series["tipped"]
    tip_idx = np.flatnonzero(tipped)
    d0, y0 = (0.0, 0.0) if start is None else (float(start[k]) for k in START_KEYS[:2])
    dist = series["distance_m"] - d0  # from the start, m, + forward
    margin = separatrix_margin(series["phi_rad"], series["pitch_rate_rad_s"], k_rad_s)
    wheel = series["wheel_speed_rad_s"]
    motor = series["motor_torque_nm"]
    push = series["push_torque_nm"]
    climb = None
    if climb_distance_m is not None:
        hit = np.flatnonzero(dist >= climb_distance_m)
        climb = float(t[hit[0]]) if hit.size else None
    steady = None
    tail = slice(int(n * (1.0 - STEADY_FRACTION)), n)
    if not tip_idx.size and n >= 4 and not np.any(np.abs(push[tail]) > 0.0):
        steady = float(np.mean(motor[tail].sum(axis=1)))
    alpha = series["ctrl_alpha"]
    return {
        "tipped": bool(ep["tipped"]),
        "tip_time_s": float(t[tip_idx[0]]) if tip_idx.size else None,
        "max_pitch_rad": float(np.max(series["pitch_rad"])),
        "min_separatrix_margin_rad_s": float(np.min(margin)),
        "time_in_region_c_s": float(np.count_nonzero(series["region"] == REGION_CODES["C"])
                                    * dt),
        "distance_m": float(ep["distance_m"]),
        "climb_time_s": climb,
        "rollback_m": float(ep["rollback_m"]),
        "rider_work_j": float(ep["rider_work_j"]),
        "motor_work_j": float(ep["motor_work_j"]),
        "steady_motor_torque_nm": steady,
        "heading_drift_rad": float(ep["heading_drift_rad"]),
        "lateral_deviation_m": float(series["lateral_deviation_m"][-1]) - y0,
        "observer_pitch_rmse_rad": _rmse(series["ctrl_theta_p"], series["pitch_rad"]),
        "observer_speed_rmse_rad_s": _rmse(series["ctrl_omega_f"], wheel.mean(axis=1)),
        "simulated_s": float(ep["simulated_s"]),
        "final_speed_m_s": float(series["forward_speed_m_s"][-1]),
        "max_alpha": None if controller == "none" else _f(np.nanmax(alpha) if
                                                          np.isfinite(alpha).any() else math.nan),
        "physics_error": physics_error,
    }
