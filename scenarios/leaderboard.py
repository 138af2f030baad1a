"""The benchmark leaderboard: one table per task, policies ranked by mean return (MD + CSV).

The ± is the population standard deviation of the episode returns (numpy's default, ddof = 0:
the spread of the episodes run, not an estimate for unseen seeds). Policies with exactly equal
mean returns share a rank.

``leaderboard.csv`` has one row per (task, policy) with the numbers of
:meth:`scenarios.evaluation.EvaluationResult.summary`; ``leaderboard.md`` shows them rounded;
``episodes.csv`` has one row per episode (seed, return, success, every episode metric).
"""

from __future__ import annotations

import csv
import io
import math
import os
import secrets
from collections.abc import Iterable, Sequence
from pathlib import Path

from scenarios.evaluation import EvaluationResult, fmt_mean_std
from wheelchair_env.tasks.episode_stats import EPISODE_METRICS

CSV_COLUMNS: tuple[str, ...] = (
    "env_id", "policy", "episodes", "return_mean", "return_std", "success_rate", "tip_rate",
    "length_mean", "rider_work_j_mean", "motor_work_j_mean", "rollback_m_mean",
    "distance_m_mean", "max_speed_m_s_mean", "abs_heading_drift_rad_mean",
)
"""Columns of ``leaderboard.csv``."""

LEADERBOARD_FILES: dict[str, str] = {"markdown": "leaderboard.md", "csv": "leaderboard.csv",
                                     "episodes": "episodes.csv"}
"""The files :func:`write_leaderboard` writes, by key."""

_MD_HEADER = ("rank", "policy", "return (mean ± population std)", "success", "tipped",
              "rider work J", "roll-back m", "heading drift (abs) rad", "max speed m/s",
              "distance m")


def _order(s: dict) -> tuple:
    mean = s["return_mean"]
    if math.isfinite(mean):
        return (0, -mean, s["policy"])
    return (1, 0.0, s["policy"])  # NaN or ±inf: unranked, after every finite mean


def rows(results: Iterable[EvaluationResult]) -> list[dict]:
    """Summary rows, grouped by task (first-seen order), best mean return first; rows whose
    mean return is not finite come last, unranked."""
    by_task: dict[str, list[dict]] = {}
    for r in results:
        by_task.setdefault(r.env_id, []).append(r.summary())
    out = []
    for task_rows in by_task.values():
        out.extend(sorted(task_rows, key=_order))
    return out


def to_markdown(summary_rows: Sequence[dict], *, title: str = "Leaderboard",
                note: str = "") -> str:
    """Markdown: a ``###`` section and a table per task."""
    lines = [f"## {title}", ""]
    if note:
        lines += [note, ""]
    task = None
    place = rank = 0
    last_mean = None
    for s in summary_rows:
        if s["env_id"] != task:
            task = s["env_id"]
            place = rank = 0
            last_mean = None
            lines += ["", f"### {task}", "", "| " + " | ".join(_MD_HEADER) + " |",
                      "|" + "|".join("---" for _ in _MD_HEADER) + "|"]
        place += 1
        if s["return_mean"] != last_mean:  # equal mean returns share a rank ("2, 2, 4")
            rank = place
            last_mean = s["return_mean"]
        cells = (
            str(rank) if math.isfinite(s["return_mean"]) else "–", f"`{s['policy']}`",
            fmt_mean_std(s["return_mean"], s["return_std"]),
            f"{s['success_rate']:.0%}", f"{s['tip_rate']:.0%}", f"{s['rider_work_j_mean']:.0f}",
            f"{s['rollback_m_mean']:.2f}", f"{s['abs_heading_drift_rad_mean']:.3f}",
            f"{s['max_speed_m_s_mean']:.2f}", f"{s['distance_m_mean']:.2f}",
        )
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines).replace("\n\n\n", "\n\n") + "\n"


def to_csv(summary_rows: Sequence[dict]) -> str:
    """CSV text of the summary rows (columns :data:`CSV_COLUMNS`, full precision)."""
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=CSV_COLUMNS, extrasaction="ignore",
                            lineterminator="\n")
    writer.writeheader()
    writer.writerows(summary_rows)
    return buf.getvalue()


def episodes_csv(results: Iterable[EvaluationResult]) -> str:
    """CSV text with one row per episode."""
    buf = io.StringIO()
    cols = ("env_id", "policy", "seed", "return", "length", "success", "terminated",
            *EPISODE_METRICS)
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(cols)
    for r in results:
        for e in r.episodes:
            writer.writerow((r.env_id, r.policy, e.seed, e.episode_return, e.length,
                             e.success, e.terminated, *(e.metrics[m] for m in EPISODE_METRICS)))
    return buf.getvalue()


def write_leaderboard(results: Sequence[EvaluationResult], out_dir: str | Path, *,
                      note: str = "") -> dict[str, Path]:
    """Write ``leaderboard.md``, ``leaderboard.csv`` and ``episodes.csv`` into ``out_dir``.

    Each is written to a temporary file beside it first (created as ``open`` would, so the
    umask sets its mode; a symlinked file's target is what gets replaced); only when all three
    are complete do they replace the files of an earlier bench, so a failure while writing
    leaves those as they were. (A rename refused after that, e.g. a folder where a file should
    be, which ``bench`` checks before running, would leave the earlier ones replaced.)

    Returns:
        ``{"markdown": path, "csv": path, "episodes": path}``.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    summary = rows(results)
    texts = {"markdown": to_markdown(summary, note=note), "csv": to_csv(summary),
             "episodes": episodes_csv(results)}
    paths = {key: out / name for key, name in LEADERBOARD_FILES.items()}
    targets = {key: p.resolve() if p.is_symlink() else p for key, p in paths.items()}
    temps: list[Path] = []
    try:  # all three written in full before any replaces an older one
        for key, text in texts.items():
            target = targets[key]
            tmp = target.with_name(f".{target.name}.{secrets.token_hex(6)}.tmp")
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)  # mode: the umask's
            temps.append(tmp)
            with os.fdopen(fd, "w", encoding="utf-8", newline="") as f:
                f.write(text)
        for key, tmp in zip(texts, temps, strict=True):
            os.replace(tmp, targets[key])
    finally:
        for tmp in temps:
            tmp.unlink(missing_ok=True)
    return paths
