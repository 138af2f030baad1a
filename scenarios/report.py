"""``report`` (paper-style figures from fresh runs) and ``demo`` (the headline comparisons)."""

from __future__ import annotations

import csv
import json
from collections.abc import Sequence
from pathlib import Path

from scenarios import figures
from scenarios.batch import run_variants
from scenarios.library import load
from scenarios.params import apply_params
from scenarios.sweep import format_table

#: tip-over variants: the conventional unit (constant α = 3) and the α law for several β.
TIP_VARIANTS: tuple[tuple[str, tuple[tuple[str, str], ...]], ...] = (
    ("conventional α=3", (("controller", "conventional"),)),
    ("paper β=0.5", (("beta", "0.5"),)),
    ("paper β=1", (("beta", "1"),)),
    ("paper β=2", (("beta", "2"),)),
    ("paper β=3", (("beta", "3"),)),
)
#: Bd values of the demo's gravity-compensation comparison, N·m·s/rad (0 = no damping term).
DEMO_BD: tuple[str, ...] = ("0", "10", "20", "40", "80")

TIP_METRICS = ("tipped", "tip_time_s", "max_pitch_rad", "min_separatrix_margin_rad_s",
               "time_in_region_c_s", "max_alpha")
HILL_METRICS = ("rollback_m", "distance_m", "climb_time_s", "steady_motor_torque_nm",
                "final_speed_m_s", "motor_work_j", "rider_work_j")


def _variants(name: str, labelled, fixed: Sequence[tuple[str, str]]):
    base = load(name)
    return [(label, (base, (*fixed, *a))) for label, a in labelled]


def _table(path_stem: Path, rows: list[dict], columns: Sequence[str]) -> str:
    path_stem.parent.mkdir(parents=True, exist_ok=True)
    with path_stem.with_suffix(".csv").open("w", newline="", encoding="utf-8") as fh:
        w = csv.DictWriter(fh, fieldnames=list(columns), extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)
    md = format_table(rows, columns)
    path_stem.with_suffix(".md").write_text(md + "\n", encoding="utf-8")
    return md


def validate(fixed: Sequence[tuple[str, str]]) -> None:
    """Check that ``fixed`` applies to every report/demo scenario (ConfigError otherwise)."""
    for name in ("tip-over", "observer", "hold-on-hill", "hill-climb", "cross-slope"):
        apply_params(load(name), fixed)


def report(out: Path, fixed: Sequence[tuple[str, str]] = (), jobs: int = 1) -> list[Path]:
    """Regenerate the paper-style figures in ``out`` from fresh runs; return the PNG paths."""
    groups = {
        "phase_plane": _variants("tip-over", TIP_VARIANTS, fixed),
        "observer": _variants("observer", [("observer", ())], fixed),
        "torques": _variants("hold-on-hill", [
            ("hill 1:12, gravity comp on", ()), ("hill 1:12, gravity comp off", (("gravity",
                                                                                  "off"),)),
            ("level, gravity comp on", (("slope_deg", "0"),)),
            ("level, gravity comp off", (("slope_deg", "0"), ("gravity", "off")))], fixed),
        "heading": _variants("cross-slope", [("lateral comp on", ()),
                                             ("lateral comp off", (("lateral", "off"),))], fixed),
    }
    flat = [v for g in groups.values() for _, v in g]
    results = iter(run_variants(flat, jobs))
    runs = {g: [(label, next(results)) for label, _ in items] for g, items in groups.items()}
    out = Path(out)
    paths = [figures.phase_plane_figure(runs["phase_plane"], out / "phase_plane.png"),
             figures.observer_figure(runs["observer"][0][1], out / "observer.png"),
             figures.torque_figure(runs["torques"], out / "torques.png"),
             figures.heading_figure(runs["heading"], out / "heading_cross_slope.png")]
    rows = [{"figure": g, "run": label, **r.metrics} for g, items in runs.items()
            for label, r in items]
    _table(out / "report_metrics", rows, ["figure", "run", "tipped", "max_pitch_rad",
                                          "min_separatrix_margin_rad_s", "rollback_m",
                                          "steady_motor_torque_nm", "heading_drift_rad",
                                          "observer_pitch_rmse_rad",
                                          "observer_speed_rmse_rad_s"])
    return paths


def demo(out: Path, fixed: Sequence[tuple[str, str]] = (), jobs: int = 1,
         rrd: bool = True) -> dict[str, str]:
    """The headline demo: β on ``tip-over``, Bd on ``hold-on-hill`` and ``hill-climb``.

    Writes tables (``.md``, ``.csv``), figures and ``tip-over.rrd`` (the β = 3 run) to ``out``;
    returns the Markdown tables by name.
    """
    from scenarios.recording import record_run

    out = Path(out)
    tip = _variants("tip-over", TIP_VARIANTS, fixed)
    bd = [(f"bd={b}", (("bd", b),)) for b in DEMO_BD]
    hold = _variants("hold-on-hill", bd, fixed)
    climb = _variants("hill-climb", bd, fixed)
    results = run_variants([v for _, v in tip + hold + climb], jobs)
    n_tip, n_bd = len(tip), len(bd)
    tip_runs = list(zip([lab for lab, _ in tip], results[:n_tip], strict=True))
    hold_runs = list(zip([lab for lab, _ in hold], results[n_tip:n_tip + n_bd], strict=True))
    climb_runs = list(zip([lab for lab, _ in climb], results[n_tip + n_bd:], strict=True))
    tables = {
        "tip-over_beta": _table(out / "tip-over_beta",
                                [{"variant": lab, **r.metrics} for lab, r in tip_runs],
                                ["variant", *TIP_METRICS]),
        "hold-on-hill_bd": _table(out / "hold-on-hill_bd",
                                  [{"bd": lab[3:], **r.metrics} for lab, r in hold_runs],
                                  ["bd", *HILL_METRICS]),
        "hill-climb_bd": _table(out / "hill-climb_bd",
                                [{"bd": lab[3:], **r.metrics} for lab, r in climb_runs],
                                ["bd", *HILL_METRICS]),
    }
    figures.phase_plane_figure(tip_runs, out / "tip-over_phase_plane.png")
    figures.torque_figure(hold_runs, out / "hold-on-hill_torques.png")
    for name, runs in (("hold-on-hill", hold_runs), ("hill-climb", climb_runs)):
        summary = [{"bd": lab[3:], **r.metrics} for lab, r in runs]
        figures.sweep_figures(summary, ["bd"], ("rollback_m", "distance_m"), out / name)
    if rrd:
        base, assignments = tip[-1][1]
        s, values = apply_params(base, assignments)
        from scenarios.runner import run_scenario

        record_run(run_scenario(s, values, body_every=10), out / "tip-over.rrd")
    (out / "tables.json").write_text(json.dumps(tables, indent=1), encoding="utf-8")
    return tables
