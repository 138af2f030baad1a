"""Paper-style figures from runs (matplotlib, Agg backend: files only, no display).

* :func:`phase_plane_figure`: (φ, ωp) with regions A/B/C, the separatrix ω = −kφ and one
  trajectory per run (Fig. 8/11);
* :func:`observer_figure`: estimates against the raw signals (Fig. 4, 5);
* :func:`torque_figure`: motor torque and speed, level vs hill, with/without gravity
  compensation (Fig. 16);
* :func:`heading_figure`: heading along a cross slope with/without lateral compensation;
* :func:`sweep_figures`: one metric against the first grid parameter per PNG.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from scenarios.runner import RunResult

LOWPASS_TIME_S = 0.02
"""Time constant of the low-pass filter applied to the encoder finite difference, s (the
conventional speed estimate the observer is compared with in Fig. 4)."""


def _save(fig, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def phase_plane_figure(runs: Sequence[tuple[str, RunResult]], path: Path) -> Path:
    """Trajectories (true φ, ωp) of ``runs`` on the phase plane with regions A, B, C."""
    fig, ax = plt.subplots(figsize=(7, 5))
    k = runs[0][1].chair.k_rad_s
    phis = np.concatenate([r.series["phi_rad"] for _, r in runs])
    rates = np.concatenate([r.series["pitch_rate_rad_s"] for _, r in runs])
    x0, x1 = min(-0.45, float(np.min(phis))) - 0.02, max(0.15, float(np.max(phis))) + 0.02
    y0, y1 = min(-0.6, float(np.min(rates))) - 0.1, max(1.0, float(np.max(rates))) + 0.1
    x = np.linspace(x0, x1, 200)
    sep = -k * x
    ax.fill_between(x, sep, y1, color="tab:red", alpha=0.12, label="C dangerous (ω > −kφ)")
    ax.fill_between(x, y0, np.minimum(sep, 0.0), color="tab:green", alpha=0.12,
                    label="A proper safety (ωp < 0)")
    ax.fill_between(x, 0.0, sep, where=(x < 0) & (sep > 0), color="tab:orange", alpha=0.12,
                    label="B semi-safety (φ < 0, ωp ≥ 0)")
    ax.plot(x, sep, "r--", lw=1, label=f"separatrix ω = −kφ, k = {k:.2f} 1/s")
    for label, r in runs:
        s = r.series
        (line,) = ax.plot(s["phi_rad"], s["pitch_rate_rad_s"], lw=1.3, label=label)
        if r.metrics["tipped"]:
            ax.plot(s["phi_rad"][-1], s["pitch_rate_rad_s"][-1], "x", color=line.get_color(),
                    ms=9)
    ax.axvline(0.0, color="k", lw=0.5)
    ax.axhline(0.0, color="k", lw=0.5)
    ax.set(xlim=(x0, x1), ylim=(y0, y1), xlabel="φ = θp − θtip, rad",
           ylabel="ωp, rad/s (+ nose-up)", title="Pitch phase plane (× = tipped)")
    ax.legend(fontsize=7, loc="upper left")
    return _save(fig, path)


def _lowpass(x: np.ndarray, dt: float, tau: float) -> np.ndarray:
    a = dt / (tau + dt)
    y = np.empty_like(x)
    acc = x[0]
    for i, v in enumerate(x):
        acc += a * (v - acc)
        y[i] = acc
    return y


def observer_figure(result: RunResult, path: Path, burst_s: float | None = 10.0) -> Path:
    """θp, ωf and d̂f: truth, observer estimate and the raw-signal alternatives."""
    s = result.series
    t, dt = s["time_s"], result.dt
    gyro_pitch = -s["obs_gyro"][:, 1]
    integrated = s["pitch_rad"][0] + np.cumsum(np.nan_to_num(gyro_pitch)) * dt
    acc = s["obs_accelerometer"]
    tilt = np.arctan2(acc[:, 0], acc[:, 2])
    enc = s["obs_encoder"].mean(axis=1)
    diff = np.concatenate([[0.0], np.diff(enc) / dt])
    fig, axes = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
    ax = axes[0]
    ax.plot(t, tilt, color="0.75", lw=0.6, label="accelerometer tilt atan2(ax, az)")
    ax.plot(t, integrated, color="tab:purple", lw=1, label="integrated gyro")
    ax.plot(t, s["pitch_rad"], "k", lw=1.2, label="truth θp")
    ax.plot(t, s["ctrl_theta_p"], "tab:orange", lw=1, label="observer θ̂p")
    ax.set(ylabel="pitch, rad (+ nose-up)")
    ax = axes[1]
    ax.plot(t, _lowpass(diff, dt, LOWPASS_TIME_S), color="0.6", lw=0.6,
            label=f"encoder finite difference, low-pass {LOWPASS_TIME_S * 1e3:.0f} ms")
    ax.plot(t, s["wheel_speed_rad_s"].mean(axis=1), "k", lw=1.2, label="truth ωf")
    ax.plot(t, s["ctrl_omega_f"], "tab:orange", lw=1, label="observer ω̂f")
    ax.set(ylabel="wheel speed, rad/s")
    ax = axes[2]
    c = result.chair
    wheel = s["wheel_speed_rad_s"].mean(axis=1)
    tau = s["push_torque_nm"].sum(axis=1) + s["motor_torque_nm"].sum(axis=1)
    implied = (c.wheel_axis_inertia_kgm2 * np.gradient(wheel, dt) if len(t) > 1 else 0.0) \
        + c.wheel_axis_damping_nms * wheel - tau
    ax.plot(t, _lowpass(implied, dt, LOWPASS_TIME_S), color="0.6", lw=0.6,
            label="Jf ω̇f + Bf ωf − τf from truth (low-pass)")
    ax.plot(t, s["ctrl_d_f"], "tab:orange", lw=1, label="observer d̂f (wheel axis)")
    ax.set(ylabel="disturbance, N·m", xlabel="time, s")
    for ax in axes:
        if burst_s is not None and t[-1] > burst_s:
            ax.axvline(burst_s, color="tab:red", ls=":", lw=1)
        ax.legend(fontsize=7, loc="best")
    axes[0].set_title("Observer against raw signals (dotted: gyro noise burst)")
    return _save(fig, path)


def torque_figure(runs: Sequence[tuple[str, RunResult]], path: Path) -> Path:
    """Summed motor torque and forward speed over time for each run (Fig. 16)."""
    fig, (a0, a1) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for label, r in runs:
        s = r.series
        a0.plot(s["time_s"], s["motor_torque_nm"].sum(axis=1), lw=1.1, label=label)
        a1.plot(s["time_s"], s["forward_speed_m_s"], lw=1.1, label=label)
    a0.set(ylabel="motor torque, both wheels, N·m (+ fwd)",
           title="Gravity compensation: no push, level vs hill")
    a1.set(ylabel="forward speed, m/s", xlabel="time, s")
    a0.legend(fontsize=7)
    return _save(fig, path)


def heading_figure(runs: Sequence[tuple[str, RunResult]], path: Path) -> Path:
    """Heading against distance travelled on a cross slope for each run."""
    fig, (a0, a1) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for label, r in runs:
        s = r.series
        d0 = r.start.get("distance_m", 0.0)  # from the start pose, as the metrics count
        h0 = r.start.get("heading_rad", float(s["heading_rad"][0]))
        a0.plot(s["distance_m"] - d0, s["heading_rad"] - h0, lw=1.1, label=label)
        a1.plot(s["distance_m"] - d0, s["lateral_deviation_m"]
                - r.start.get("lateral_deviation_m", 0.0), lw=1.1, label=label)
    a0.set(ylabel="heading change, rad (+ left)", title="Cross slope (right side lower)")
    a1.set(ylabel="lateral deviation from the start, m (+ left)",
           xlabel="distance from the start, m")
    a0.legend(fontsize=7)
    return _save(fig, path)


def sweep_figures(summary: Sequence[dict[str, Any]], grid_names: Sequence[str],
                  metrics: Sequence[str], out_dir: Path) -> list[Path]:
    """One PNG per numeric metric: metric against the first grid parameter, one line per
    combination of the others (means over seeds)."""
    if not grid_names or not summary:
        return []
    first, rest = grid_names[0], list(grid_names[1:])
    paths = []
    for m in metrics:
        if m == "physics_error" or all(e.get(m) is None for e in summary):
            continue
        fig, ax = plt.subplots(figsize=(6, 4))
        groups: dict[tuple, list] = {}
        for e in summary:
            groups.setdefault(tuple(e[g] for g in rest), []).append(e)
        for combo, es in groups.items():
            xs = [e[first] for e in es]
            ys = [np.nan if e.get(m) is None else e[m] for e in es]
            try:
                xv = [float(x) for x in xs]
            except ValueError:
                xv = list(range(len(xs)))
                ax.set_xticks(xv, xs)
            label = ", ".join(f"{g}={v}" for g, v in zip(rest, combo, strict=True)) or m
            ax.plot(xv, ys, "o-", label=label)
        ax.set(xlabel=first, ylabel=m, title=f"{m} vs {first}")
        ax.legend(fontsize=7)
        paths.append(_save(fig, Path(out_dir) / f"{m}_vs_{first}.png"))
    return paths
