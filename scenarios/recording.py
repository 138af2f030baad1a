"""rerun recorder: writes what a run produced (a :class:`RunResult`) as a rerun recording.

The env and controllers never import rerun; this module takes the finished run's arrays and
sends them in columns (``rr.send_columns``: one call per entity, not one ``rr.log`` per step).
Timeline ``sim_time`` (s). Entities:

* ``world/terrain/<geom>``, ``world/chair/<body>/<geom>``: static shapes; ``world/chair/<body>``
  carries the body pose over time (Transform3D columns).
* ``signals/<quantity>/<series>``: truth against estimates (θp, ωp, ωf, disturbance), torques
  (push, assist, gravity, lateral, total), α, region codes (A 0, B 1, C 2, none −1).
* ``phase_plane/trajectory`` (true (φ, ωp), one point per sample, plus the whole path),
  ``phase_plane/estimate``, ``phase_plane/separatrix`` (ω = −kφ).
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from scenarios.runner import RunResult

APP_ID = "wheelchair-testbed"
TIMELINE = "sim_time"
PHASE_EVERY = 10
"""Phase-plane points are sent every 10th control step (100 Hz at 1 kHz): smooth to the eye,
ten times fewer points to draw."""

#: signals/<group>/<series> → (series key in RunResult.series, column or None, scale).
SIGNALS: dict[str, dict[str, tuple[str, int | None]]] = {
    "pitch": {"truth": ("pitch_rad", None), "estimate": ("ctrl_theta_p", None)},
    "pitch_rate": {"truth": ("pitch_rate_rad_s", None), "estimate": ("ctrl_omega_p", None)},
    "wheel_speed": {"truth": ("wheel_speed_mean", None), "estimate": ("ctrl_omega_f", None)},
    "disturbance": {"estimate": ("ctrl_d_f", None), "model_implied": ("d_f_implied", None)},
    "torque": {"push": ("push_sum", None), "assist": ("assist_sum", None),
               "gravity": ("gravity_sum", None), "lateral_left": ("ctrl_torque_lateral", 0),
               "total": ("motor_sum", None)},
    "alpha": {"alpha": ("ctrl_alpha", None)},
    "region": {"truth": ("region", None), "estimate": ("ctrl_region", None)},
}


def derived_series(result: RunResult) -> dict[str, np.ndarray]:
    """Sums over the wheels and the model-implied wheel-axis disturbance.

    ``d_f_implied`` = Jf ω̇f + Bf ωf − τf (N·m): the disturbance the observer's wheel model
    (SPEC §3, eq. 2) would need to explain the true motion under the true total torque τf.
    """
    s = result.series
    wheel = s["wheel_speed_rad_s"].mean(axis=1)
    tau = s["push_torque_nm"].sum(axis=1) + s["motor_torque_nm"].sum(axis=1)
    accel = np.gradient(wheel, result.dt) if len(wheel) > 1 else np.zeros_like(wheel)
    c = result.chair
    return {
        "wheel_speed_mean": wheel,
        "push_sum": s["push_torque_nm"].sum(axis=1),
        "assist_sum": s["ctrl_torque_assist"].sum(axis=1),
        "gravity_sum": s["ctrl_torque_gravity"].sum(axis=1),
        "motor_sum": s["motor_torque_nm"].sum(axis=1),
        "d_f_implied": c.wheel_axis_inertia_kgm2 * accel + c.wheel_axis_damping_nms * wheel - tau,
    }


def blueprint() -> rrb.Blueprint:
    """3-D view left; time series in the middle; phase plane right."""
    series = [rrb.TimeSeriesView(origin=f"/signals/{g}", name=g) for g in SIGNALS]
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial3DView(origin="/world", name="chair"),
            rrb.Vertical(*series[:4]),
            rrb.Vertical(rrb.Spatial2DView(origin="/phase_plane", name="phase plane (φ, ωp)"),
                         *series[4:]),
            column_shares=[2, 2, 2],
        ),
        collapse_panels=True,
    )


def _shape(shape) -> rr.AsComponents:
    kind, size, rgba = shape.kind, shape.size, [shape.rgba]
    if kind == "box":
        return rr.Boxes3D(half_sizes=[size], colors=rgba, fill_mode="solid")
    if kind in ("ellipsoid", "sphere"):
        half = size if kind == "ellipsoid" else (size[0],) * 3
        return rr.Ellipsoids3D(half_sizes=[half], colors=rgba, fill_mode="solid")
    if kind == "capsule":
        return rr.Capsules3D(lengths=[2 * size[1]], radii=[size[0]],
                             translations=[[0.0, 0.0, -size[1]]], colors=rgba)
    return rr.Cylinders3D(lengths=[2 * size[1]], radii=[size[0]], colors=rgba)


def _xyzw(wxyz: np.ndarray) -> np.ndarray:
    return np.asarray(wxyz)[..., [1, 2, 3, 0]]


def _durations(t_s: np.ndarray) -> np.ndarray:
    """Times, s, as timedelta64[ns] rounded to the nanosecond (rerun's float path truncates:
    1.031 s became 1.030999999 s)."""
    return np.round(np.asarray(t_s, dtype=float) * 1e9).astype(np.int64).astype(
        "timedelta64[ns]")


def _log_scene(rec: rr.RecordingStream, result: RunResult) -> None:
    rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    for sh in result.geoms:
        parent = "world/terrain" if sh.body == "world" else f"world/chair/{sh.body}"
        path = f"{parent}/{sh.name}"
        rec.log(path, rr.Transform3D(translation=sh.pos, quaternion=_xyzw(sh.quat)), static=True)
        rec.log(path, _shape(sh), static=True)
    if len(result.body_time_s):
        t = rr.TimeColumn(TIMELINE, duration=_durations(result.body_time_s))
        for body, (pos, quat) in result.bodies.items():
            rr.send_columns(f"world/chair/{body}", indexes=[t],
                            columns=rr.Transform3D.columns(translation=pos,
                                                           quaternion=_xyzw(quat)),
                            recording=rec)


def _log_signals(rec: rr.RecordingStream, result: RunResult) -> None:
    s = {**result.series, **derived_series(result)}
    t = rr.TimeColumn(TIMELINE, duration=_durations(s["time_s"]))
    for group, members in SIGNALS.items():
        for name, (key, col) in members.items():
            y = np.asarray(s[key], dtype=float)
            y = y[:, col] if col is not None else y
            path = f"signals/{group}/{name}"
            rec.log(path, rr.SeriesLines(names=name), static=True)
            rr.send_columns(path, indexes=[t], columns=rr.Scalars.columns(scalars=y),
                            recording=rec)


def _log_phase_plane(rec: rr.RecordingStream, result: RunResult) -> None:
    s = result.series
    k = result.chair.k_rad_s
    sel = slice(None, None, PHASE_EVERY)
    t = rr.TimeColumn(TIMELINE, duration=_durations(s["time_s"][sel]))
    truth = np.column_stack([s["phi_rad"], s["pitch_rate_rad_s"]])
    est = np.column_stack([s["ctrl_phi"], s["ctrl_omega_p"]])
    # y down in 2-D views: plot −ωp so that "nose-up faster" is up on screen.
    flip = np.array([1.0, -1.0])
    rec.log("phase_plane/path", rr.LineStrips2D([truth * flip], colors=[(80, 80, 80)]),
            static=True)
    phi = np.linspace(min(-0.5, float(np.min(s["phi_rad"]))), 0.2, 50)
    rec.log("phase_plane/separatrix",
            rr.LineStrips2D([np.column_stack([phi, -k * phi]) * flip], colors=[(220, 40, 40)],
                            labels=["separatrix ω = −kφ"]), static=True)
    for path, pts, color in (("phase_plane/trajectory", truth, (30, 120, 230)),
                             ("phase_plane/estimate", est, (240, 150, 20))):
        ok = pts[sel]
        rr.send_columns(path, indexes=[t],
                        columns=rr.Points2D.columns(positions=ok * flip), recording=rec)
        rec.log(path, rr.Points2D.from_fields(colors=[color], radii=[0.01]), static=True)


def default_recording_id(result: RunResult) -> str:
    """Scenario name, seed and 8 hex digits of a hash of the scenario as run (after --set):
    runs that differ in any setting get different ids, so rerun keeps them apart when they
    are opened together (it merges files that share an id)."""
    sc = result.scenario
    digest = hashlib.sha256(repr(sc).encode()).hexdigest()[:8]
    return f"{sc.name}-{sc.seed}-{digest}"


def record_run(result: RunResult, path: str | Path | None = None, *, spawn: bool = False,
               recording_id: str | None = None) -> None:
    """Write ``result`` to an ``.rrd`` file (``path``) or stream it to a spawned viewer.

    Args:
        result: a finished run (for the 3-D view, run it with ``body_every > 0``).
        path: the ``.rrd`` to write, or None.
        spawn: open a rerun viewer and stream to it.
        recording_id: rerun recording id (default: scenario name, seed and a short hash of the
            scenario as run, so two runs that differ only in a --set value are two recordings
            when opened together).
    """
    if (path is None) == (not spawn):
        # rerun's save() and spawn() each replace the other's sink: both would write an
        # empty file. To keep and watch a run, save it and open the file: rerun FILE.rrd
        raise ValueError("record_run needs exactly one of a path or spawn=True")
    rec = rr.RecordingStream(APP_ID, recording_id=recording_id or default_recording_id(result))
    bp = blueprint()
    if path is not None:
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        rec.save(str(path), default_blueprint=bp)
    else:
        rec.spawn(default_blueprint=bp)
    _log_scene(rec, result)
    _log_signals(rec, result)
    _log_phase_plane(rec, result)
    rec.flush()
    rec.disconnect()
