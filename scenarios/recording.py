"""rerun recorder: writes what a run produced (a :class:`RunResult`) as a rerun recording.

The env and controllers never import rerun; this module takes the finished run's arrays and
sends them in columns (``rr.send_columns``: one call per entity). Timeline ``sim_time`` (s).

* ``world/terrain/<geom>``, ``world/chair/<body>/<geom>``: static shapes; ``world/chair/<body>``
  carries the body pose over time. ``world/follow_camera`` moves with the chair's frame (its
  position only) at :data:`CAMERA_OFFSET_M`; its ``lens`` (a pinhole looking at the chair) is
  what the 3-D view's eye tracks, so the view follows the chair at a fixed distance.
* ``signals/<panel>/<series>``: one entity per line of :data:`PANELS`; each legend name carries
  its unit. Colours: truth blue, estimate orange, model-implied purple; the torques (per wheel,
  not summed) each their own colour, the same in the left- and right-wheel panels.
* ``signals/region/<truth|estimate>/<A|B|C|none>``: the phase-plane region as points at its
  code (A 0, B 1, C 2, none −1), one entity per region so the legend is the key.
* ``phase_plane/plot/...``: true (φ, ωp) logged as is; the ``plot`` transform scales the axes to
  a square and flips ωp (2-D views point y down) so nose-up is up, while hover reads the logged,
  true values. Axes, ticks and the separatrix ωp = −kφ are drawn as entities.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from scenarios.metrics import REGION_CODES
from scenarios.runner import RunResult

APP_ID = "wheelchair-testbed"
TIMELINE = "sim_time"
PHASE_EVERY = 10
"""Phase-plane markers are sent every 10th control step (100 Hz at 1 kHz)."""
CHAIR_BODY = "frame"
"""The body the follow camera keeps in view."""
CAMERA = "world/follow_camera/lens"
"""The follow camera (a pinhole): its parent follows the chair's frame; the 3-D eye tracks it."""
CAMERA_OFFSET_M = (1.0, -3.4, 1.2)
"""Camera position from the chair's frame, m (world axes: beside, a little ahead, above)."""
CAMERA_FOV_Y_RAD = 0.9
"""The camera's vertical field of view, rad (about 52°)."""

RGB = tuple[int, int, int]
#: Colours: the Okabe-Ito colour-blind-safe palette, plus a violet separatrix and greys.
TRUTH, ESTIMATE, MODEL = (0, 114, 178), (230, 159, 0), (204, 121, 167)
SEPARATRIX = (120, 60, 200)
TORQUE_COLORS: dict[str, RGB] = {"push": (0, 158, 115), "assist": (86, 180, 233),
                                 "gravity": (213, 94, 0), "lateral": (204, 121, 167),
                                 "motor": (110, 110, 110)}
REGION_COLORS: dict[str, RGB] = {"A": (0, 158, 115), "B": (230, 159, 0), "C": (213, 94, 0),
                                 "none": (150, 150, 150)}
REGION_MARKERS = {"truth": ("circle", 4.0), "estimate": ("cross", 3.0)}
"""Marker shape and size (UI points) of the region points, per source."""


@dataclass(frozen=True)
class Series:
    """One line: legend name (with unit), series key, column of a per-wheel key, colour."""

    name: str
    key: str
    color: RGB
    column: int | None = None


def _torques(wheel: int) -> dict[str, Series]:
    keys = {"push": ("push (rider)", "push_torque_nm"), "assist": ("assist", "ctrl_torque_assist"),
            "gravity": ("gravity comp.", "ctrl_torque_gravity"),
            "lateral": ("lateral comp.", "ctrl_torque_lateral"),
            "motor": ("motor, applied", "motor_torque_nm")}
    return {k: Series(f"{label} [N·m]", key, TORQUE_COLORS[k], wheel)
            for k, (label, key) in keys.items()}


#: Time-series panels: signals/<panel>/<series> → :class:`Series`; panel titles in TITLES.
PANELS: dict[str, dict[str, Series]] = {
    "pitch": {"truth": Series("θp truth [rad]", "pitch_rad", TRUTH),
              "estimate": Series("θp estimate [rad]", "ctrl_theta_p", ESTIMATE)},
    "pitch_rate": {"truth": Series("ωp truth [rad/s]", "pitch_rate_rad_s", TRUTH),
                   "estimate": Series("ωp estimate [rad/s]", "ctrl_omega_p", ESTIMATE)},
    "wheel_speed": {"truth": Series("ωf truth, wheel mean [rad/s]", "wheel_speed_mean", TRUTH),
                    "estimate": Series("ωf estimate [rad/s]", "ctrl_omega_f", ESTIMATE)},
    "disturbance": {"estimate": Series("d_f estimate [N·m]", "ctrl_d_f", ESTIMATE),
                    "model_implied": Series("d_f model-implied [N·m]", "d_f_implied", MODEL)},
    "torque_left": _torques(0),
    "torque_right": _torques(1),
    "alpha": {"alpha": Series("α [1]", "ctrl_alpha", (86, 180, 233))},
}
TITLES = {"pitch": "pitch θp [rad]", "pitch_rate": "pitch rate ωp [rad/s]",
          "wheel_speed": "wheel speed ωf [rad/s]",
          "disturbance": "disturbance d_f [N·m] (y range fits the estimate)",
          "disturbance_model": "d_f model-implied [N·m] (full range)",
          "torque_left": "torque, left wheel [N·m]", "torque_right": "torque, right wheel [N·m]",
          "alpha": "assist ratio α [1]", "region": "region (A 0, B 1, C 2, none −1)"}
REGION_SOURCES = {"truth": "region", "estimate": "ctrl_region"}
REGION_NAMES = {code: ("none" if name == "" else name) for name, code in REGION_CODES.items()}
"""Region code → entity name (``A``, ``B``, ``C``, ``none``)."""


def derived_series(result: RunResult) -> dict[str, np.ndarray]:
    """The wheels' mean speed, rad/s, and the model-implied wheel-axis disturbance, N·m.

    ``d_f_implied`` = Jf ω̇f + Bf ωf − τf (N·m): the disturbance the observer's wheel model
    (SPEC §3, eq. 2) would need to explain the true motion under the true total torque τf.
    """
    s = result.series
    wheel = s["wheel_speed_rad_s"].mean(axis=1)
    tau = s["push_torque_nm"].sum(axis=1) + s["motor_torque_nm"].sum(axis=1)
    accel = np.gradient(wheel, result.dt) if len(wheel) > 1 else np.zeros_like(wheel)
    c = result.chair
    return {"wheel_speed_mean": wheel,
            "d_f_implied": c.wheel_axis_inertia_kgm2 * accel + c.wheel_axis_damping_nms * wheel
            - tau}


def robust_range(y: np.ndarray, whole: np.ndarray | None = None,
                 pad: float = 0.1) -> tuple[float, float]:
    """The 1st to 99th percentile of the finite values of ``y`` (a range that a few outliers
    do not stretch), widened to hold all of ``whole``, padded by ``pad`` of the span (the unit
    of ``y``)."""
    y = np.ravel(y)[np.isfinite(np.ravel(y))]
    w = np.zeros(0) if whole is None else np.ravel(whole)[np.isfinite(np.ravel(whole))]
    if y.size + w.size == 0:
        return -1.0, 1.0
    lo, hi = np.percentile(y, [1.0, 99.0]) if y.size else (w.min(), w.max())
    if w.size:
        lo, hi = min(lo, w.min()), max(hi, w.max())
    span = max(hi - lo, 1e-6)
    return float(lo - pad * span), float(hi + pad * span)


@dataclass(frozen=True)
class PhaseFrame:
    """The phase plane's bounds (φ rad, ωp rad/s) and the scale that makes them a unit square."""

    phi: tuple[float, float]
    omega: tuple[float, float]

    @classmethod
    def fit(cls, *points: np.ndarray) -> PhaseFrame:
        """Bounds of the finite (φ, ωp) rows of ``points`` and the origin, padded by 10 %."""
        p = np.vstack([np.asarray(a, dtype=float) for a in points] + [np.zeros((1, 2))])
        p = p[np.all(np.isfinite(p), axis=1)]
        lo, hi = p.min(axis=0), p.max(axis=0)
        pad = 0.1 * np.maximum(hi - lo, 1e-3)
        return cls((float(lo[0] - pad[0]), float(hi[0] + pad[0])),
                   (float(lo[1] - pad[1]), float(hi[1] + pad[1])))

    @property
    def scale(self) -> tuple[float, float, float]:
        """The ``plot`` entity's scale: 1/span on φ, −1/span on ωp (y up on screen)."""
        return (1.0 / (self.phi[1] - self.phi[0]), -1.0 / (self.omega[1] - self.omega[0]), 1.0)

    def view_bounds(self) -> rrb.VisualBounds2D:
        """The fitted bounds in the view's (scaled, flipped) coordinates."""
        sx, sy, _ = self.scale
        return rrb.VisualBounds2D(x_range=sorted(v * sx for v in self.phi),
                                  y_range=sorted(v * sy for v in self.omega))


def nice_ticks(lo: float, hi: float, count: int = 4) -> np.ndarray:
    """About ``count`` round tick values (1, 2 or 5 × 10ⁿ apart) within [lo, hi], 0 excluded."""
    raw = (hi - lo) / count
    mag = 10.0 ** np.floor(np.log10(raw))
    step = mag * min((m for m in (1.0, 2.0, 5.0, 10.0) if m * mag >= raw), default=10.0)
    ticks = np.arange(np.ceil(lo / step), np.floor(hi / step) + 1) * step
    return ticks[np.abs(ticks) > step / 2]


def camera_rotation(offset: tuple[float, float, float]) -> np.ndarray:
    """Rotation (3, 3) from the camera's RDF axes (x right, y down, z forward) to the world's
    (z up), for a camera at ``offset`` from its target looking at it."""
    forward = -np.asarray(offset, dtype=float) / np.linalg.norm(offset)
    right = np.cross(forward, (0.0, 0.0, 1.0))
    right /= np.linalg.norm(right)
    return np.column_stack([right, np.cross(forward, right), forward])


def blueprint(result: RunResult) -> rrb.Blueprint:
    """Chair (eye tracking the frame) over the phase plane; states; torques, α and region."""
    s = {**result.series, **derived_series(result)}

    def series_view(panel: str, **kw) -> rrb.TimeSeriesView:
        return rrb.TimeSeriesView(origin=f"/signals/{panel}", name=TITLES[panel], **kw)

    frame = PhaseFrame.fit(np.column_stack([s["phi_rad"], s["pitch_rate_rad_s"]]),
                           np.column_stack([s["ctrl_phi"], s["ctrl_omega_p"]]))
    chair = rrb.Spatial3DView(
        origin="/world", name="chair (follow camera)",
        eye_controls=rrb.EyeControls3D(tracking_entity=f"/{CAMERA}", eye_up=(0.0, 0.0, 1.0)))
    phase = rrb.Spatial2DView(origin="/phase_plane", name="phase plane (φ [rad], ωp [rad/s])",
                              visual_bounds=frame.view_bounds())
    d_range = robust_range(s["d_f_implied"], whole=s["ctrl_d_f"])
    disturbance = series_view("disturbance", axis_y=rrb.ScalarAxis(range=d_range))
    model = rrb.TimeSeriesView(origin="/signals/disturbance",
                               contents="/signals/disturbance/model_implied",
                               name=TITLES["disturbance_model"])
    region = series_view("region", axis_y=rrb.ScalarAxis(range=(-1.5, 2.5)))
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(chair, phase, row_shares=[3, 2]),
            rrb.Vertical(*(series_view(p) for p in ("pitch", "pitch_rate", "wheel_speed")),
                         disturbance, model),
            rrb.Vertical(series_view("torque_left"), series_view("torque_right"),
                         series_view("alpha"), region),
            column_shares=[3, 2, 2],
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
        if CHAIR_BODY in result.bodies:
            follow = result.bodies[CHAIR_BODY][0] + np.asarray(CAMERA_OFFSET_M)
            rr.send_columns(CAMERA.rsplit("/", 1)[0], indexes=[t],
                            columns=rr.Transform3D.columns(translation=follow), recording=rec)
            rec.log(CAMERA, rr.Transform3D(mat3x3=camera_rotation(CAMERA_OFFSET_M)),
                    rr.Pinhole(fov_y=CAMERA_FOV_Y_RAD, aspect_ratio=16 / 9,
                               camera_xyz=rr.ViewCoordinates.RDF, image_plane_distance=0.2),
                    static=True)


def _log_signals(rec: rr.RecordingStream, result: RunResult) -> None:
    s = {**result.series, **derived_series(result)}
    time_s = s["time_s"]
    t = rr.TimeColumn(TIMELINE, duration=_durations(time_s))
    for panel, members in PANELS.items():
        for leaf, ser in members.items():
            y = np.asarray(s[ser.key], dtype=float)
            y = y[:, ser.column] if ser.column is not None else y
            path = f"signals/{panel}/{leaf}"
            width = 2.5 if leaf == "motor" else 1.5
            rec.log(path, rr.SeriesLines(names=ser.name, colors=[ser.color], widths=width),
                    static=True)
            rr.send_columns(path, indexes=[t], columns=rr.Scalars.columns(scalars=y),
                            recording=rec)
    for source, key in REGION_SOURCES.items():
        codes = np.asarray(s[key])
        marker, size = REGION_MARKERS[source]
        for code, name in REGION_NAMES.items():
            hit = codes == code
            if name == "none" and not hit.any():
                continue
            path = f"signals/region/{source}/{name}"
            rec.log(path, rr.SeriesPoints(names=f"{source}: {name} ({code})",
                                          colors=[REGION_COLORS[name]], markers=marker,
                                          marker_sizes=size), static=True)
            if hit.any():
                rr.send_columns(path, indexes=[rr.TimeColumn(TIMELINE,
                                                             duration=_durations(time_s[hit]))],
                                columns=rr.Scalars.columns(scalars=codes[hit].astype(float)),
                                recording=rec)


def _log_phase_plane(rec: rr.RecordingStream, result: RunResult) -> None:
    s = result.series
    k = result.chair.k_rad_s
    truth = np.column_stack([s["phi_rad"], s["pitch_rate_rad_s"]])
    est = np.column_stack([s["ctrl_phi"], s["ctrl_omega_p"]])
    f = PhaseFrame.fit(truth, est)
    (p0, p1), (w0, w1) = f.phi, f.omega
    rec.log("phase_plane/plot", rr.Transform3D(scale=f.scale), static=True)
    thin, grey = rr.Radius.ui_points(0.75), (140, 140, 140)
    rec.log("phase_plane/plot/axis_phi",
            rr.LineStrips2D([[[p0, 0.0], [p1, 0.0]]], radii=thin, colors=[grey],
                            draw_order=-10.0), static=True)
    rec.log("phase_plane/plot/axis_omega",
            rr.LineStrips2D([[[0.0, w0], [0.0, w1]]], radii=thin, colors=[grey],
                            draw_order=-10.0), static=True)
    tp, tw = nice_ticks(p0, p1), nice_ticks(w0, w1)
    dp, dw = 0.015 * (p1 - p0), 0.015 * (w1 - w0)
    marks = [[[x, -dw], [x, dw]] for x in tp] + [[[-dp, y], [dp, y]] for y in tw]
    rec.log("phase_plane/plot/ticks",
            rr.LineStrips2D(marks, radii=thin, colors=[grey], draw_order=-10.0), static=True)
    rec.log("phase_plane/plot/tick_labels",
            rr.Points2D([[x, 0.0] for x in tp] + [[0.0, y] for y in tw] + [[p1, 0.0], [0.0, w1]],
                        labels=[f"{x:g}" for x in tp] + [f"{y:g}" for y in tw]
                        + ["φ [rad]", "ωp [rad/s]"],
                        radii=rr.Radius.ui_points(0.5), colors=[grey], show_labels=True),
            static=True)
    lo, hi = max(p0, -w1 / k), min(p1, -w0 / k)
    rec.log("phase_plane/plot/separatrix",
            rr.LineStrips2D([[[lo, -k * lo], [hi, -k * hi]]], radii=rr.Radius.ui_points(1.5),
                            colors=[SEPARATRIX], labels=[f"separatrix ωp = −kφ, k={k:.2f} 1/s"],
                            draw_order=-5.0), static=True)
    sel = slice(None, None, PHASE_EVERY)
    time_s = s["time_s"][sel]
    for name, pts, color, radius in (("truth", truth, TRUTH, 5.0),
                                     ("estimate", est, ESTIMATE, 4.0)):
        ok = np.all(np.isfinite(pts), axis=1)
        rec.log(f"phase_plane/plot/{name}_path",
                rr.LineStrips2D([pts[ok]], radii=rr.Radius.ui_points(radius / 4), colors=[color],
                                draw_order=1.0 if name == "estimate" else 0.0), static=True)
        path = f"phase_plane/plot/{name}"
        rec.log(path, rr.Points2D.from_fields(colors=[color],
                                              radii=rr.Radius.ui_points(radius)), static=True)
        ok = ok[sel]
        if ok.any():
            rr.send_columns(path, indexes=[rr.TimeColumn(TIMELINE,
                                                         duration=_durations(time_s[ok]))],
                            columns=rr.Points2D.columns(positions=pts[sel][ok]), recording=rec)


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
    bp = blueprint(result)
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
