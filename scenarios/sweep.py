"""Parameter sweeps: grid × seeds on any ``concurrent.futures.Executor``, resumable CSV.

* Plan: the Cartesian product of the ``--grid`` values (in the order given) times ``seeds``
  replicates. Replicate ``j`` runs with seed :func:`derive_seed` (base seed, j): derived only
  from the base seed and the replicate index, never from the worker or the finishing order, and
  the same for every grid point (common random numbers: two β values see the same sensor noise,
  so their difference is the effect of β).
* Execution: the runs still to do are cut, in plan order, into the fewest batches of at most
  ``batch_size`` that give every worker as many (:func:`split_batches`); each batch is one
  lockstep :class:`~wheelchair_env.batch.ChairBatch` (:func:`run_points`). ``jobs = 1`` runs them in
  this process; otherwise a pool of warm worker processes (:func:`scenarios.pool.process_pool`:
  forked while this process has one thread, so workers start in milliseconds), or any
  executor given (e.g. Dask's ``distributed.Client(address).get_executor()``). The batches
  are all submitted at once and the workers pull the next one as they finish. The parent only
  writes rows.
* Results: the rows of a batch are appended to ``results.csv`` as it returns, each flushed +
  fsynced at once, so an interrupted sweep loses at most the batches in flight. Re-running the
  same sweep skips the rows already present (key = scenario + grid values + seed); a torn last
  line left by a crash is dropped and re-run.
* Identity: ``sweep.json`` in the folder records the base scenario, fully resolved (file
  contents, ``--set``, ``--controller``; before the grid) and its short hash
  (:func:`scenario_hash`). A sweep refuses to resume into a folder made from a different base
  scenario, so a changed file or ``--set`` never reuses stale rows.
* Names: ``seed`` is the sweep's own (``--seed`` base seed, ``--seeds`` replicates), so neither
  ``--grid`` nor ``--set`` may name it; grid names must differ from the CSV's ID columns and
  each grid value may appear once (``1`` and ``1.0`` are the same value).
"""

from __future__ import annotations

import csv
import dataclasses
import hashlib
import io
import itertools
import json
import os
from collections.abc import Callable, Sequence
from concurrent.futures import Executor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from scenarios.blas_threads import blas_thread_limit
from scenarios.metrics import METRIC_NAMES
from scenarios.params import apply_params, parse_value
from scenarios.pool import process_pool
from scenarios.scenario import Scenario
from wheelchair_core.errors import ConfigError, check_int

RESULTS_FILE = "results.csv"
SWEEP_FILE = "sweep.json"
"""The folder's identity: the resolved base scenario and its :func:`scenario_hash`."""
MAX_SEED = 2**32 - 1
"""Largest base seed. ``SeedSequence`` takes any integer ≥ 0; the replicates' env seeds it
derives are 32-bit (:func:`derive_seed`), and a base seed of the same width keeps the
``--seed`` the CSV records readable. A limit of convention, not of the env."""
SWEEP_WORKER_MODULES: tuple[str, ...] = ("scenarios.runner",)
"""What a sweep worker imports before its first run (the env, controllers, metrics)."""
ID_COLUMNS: tuple[str, ...] = ("key", "scenario", "controller", "replicate", "seed")
DEFAULT_BATCH_SIZE = 32
"""Runs a worker steps together by default (``--batch-size``): enough to spread the per-step
cost of the Python loop and the controller over many chairs; 32 ten-second runs hold ≈ 0.12 GB
of time series while they run (twice that while the results are cut out)."""


def derive_seed(base_seed: int, replicate: int) -> int:
    """Seed of replicate ``replicate``: ``SeedSequence([base_seed, replicate])``, 32 bits."""
    return int(np.random.SeedSequence([int(base_seed), int(replicate)]).generate_state(1)[0])


@dataclass(frozen=True)
class SweepPoint:
    """One run of a sweep.

    Attributes:
        index: position in the plan (grid order, then replicate).
        replicate: seed replicate j (0-based).
        seed: env seed of the run.
        assignments: the grid values of this point, ``((name, text), ...)`` in grid order.
        key: the resume key, scenario + grid values + seed.
    """

    index: int
    replicate: int
    seed: int
    assignments: tuple[tuple[str, str], ...]
    key: str


def run_key(scenario: str, assignments: Sequence[tuple[str, str]], seed: int) -> str:
    """The resume key, e.g. ``"tip-over|beta=3|seed=123"`` (grid names sorted)."""
    params = ";".join(f"{k}={v}" for k, v in sorted(assignments))
    return f"{scenario}|{params}|seed={seed}"


_IDENTITY_EXCLUDED = ("seed", "description", "metrics")
"""Scenario fields left out of :func:`scenario_hash`: every run's seed is the sweep's, and the
other two only change what is printed (the CSV has every metric)."""


def scenario_hash(scenario: Scenario) -> str:
    """A short stable hash (12 hex digits of SHA-256 over sorted JSON) of everything in
    ``scenario`` that changes a run, for :data:`SWEEP_FILE`."""
    return hashlib.sha256(json.dumps(_identity(scenario), sort_keys=True, default=str).encode()
                          ).hexdigest()[:12]


def _identity(scenario: Scenario) -> dict[str, Any]:
    data = dataclasses.asdict(scenario)
    return {k: v for k, v in data.items() if k not in _IDENTITY_EXCLUDED}


def check_grid(grid: Sequence[tuple[str, Sequence[str]]],
               fixed: Sequence[tuple[str, str]] = ()) -> None:
    """Refuse ``seed`` in ``--set`` or ``--grid``, grid names that are CSV ID columns, and
    repeated grid values (after parsing: ``1`` and ``1.0`` are one value).

    Raises:
        ConfigError: naming the option and the offending name or value.
    """
    for key, text in fixed:
        if key == "seed":
            raise ConfigError("--set seed", text, "not in a sweep: use --seed S for the base "
                              "seed and --seeds N for the replicates")
    for name, values in grid:
        if name == "seed":
            raise ConfigError("--grid seed", ",".join(values), "not a grid name: use --seed S "
                              "for the base seed and --seeds N for the replicates")
        if name in ID_COLUMNS:
            raise ConfigError("--grid " + name, ",".join(values), "a name other than the "
                              "results' ID columns " + ", ".join(ID_COLUMNS)
                              + (" (run one sweep per --controller)"
                                 if name == "controller" else ""))
        seen: list[Any] = []
        for text in values:
            v = parse_value(name, text)
            if v in seen:
                raise ConfigError("--grid " + name, text, "each value once (it repeats "
                                  + repr(values[seen.index(v)]) + ")")
            seen.append(v)


def check_base_seed(seed: Any) -> int:
    """``seed`` if it is an integer in [0, :data:`MAX_SEED`], else ConfigError on ``--seed``."""
    return check_int("--seed", seed, 0, MAX_SEED)


def parse_grid(specs: Sequence[str]) -> list[tuple[str, list[str]]]:
    """``["beta=0.5,1", "bd=0,40"]`` → ``[("beta", ["0.5", "1"]), ("bd", ["0", "40"])]``."""
    grid = []
    for spec in specs:
        name, sep, values = spec.partition("=")
        vals = [v.strip() for v in values.split(",") if v.strip()]
        if not sep or not name.strip() or not vals:
            raise ConfigError("--grid", spec, "name=v1,v2,... e.g. beta=0.5,1,2,3")
        if any(name.strip() == g[0] for g in grid):
            raise ConfigError("--grid", spec, "each name once")
        grid.append((name.strip(), vals))
    return grid


def plan_sweep(scenario: Scenario, grid: Sequence[tuple[str, Sequence[str]]], seeds: int,
               base_seed: int, fixed: Sequence[tuple[str, str]] = ()) -> list[SweepPoint]:
    """Every run of the sweep, validated (a bad value raises ConfigError before any run).

    Args:
        scenario: the base scenario.
        grid: ``[(name, [text, ...]), ...]``.
        seeds: number of seed replicates, ≥ 1.
        base_seed: the base seed of :func:`derive_seed`.
        fixed: ``--set`` assignments applied to every point before the grid's.
    """
    if isinstance(seeds, bool) or not isinstance(seeds, int) or seeds < 1:
        raise ConfigError("--seeds", seeds, "an integer ≥ 1")
    check_base_seed(base_seed)
    check_grid(grid, fixed)
    names = [g[0] for g in grid]
    points = []
    combos = itertools.product(*(g[1] for g in grid)) if grid else [()]
    for combo in combos:
        assignments = tuple(zip(names, combo, strict=True))
        apply_params(scenario, [*fixed, *assignments])  # validate once per grid point
        for j in range(seeds):
            seed = derive_seed(base_seed, j)
            points.append(SweepPoint(len(points), j, seed, assignments,
                                     run_key(scenario.name, assignments, seed)))
    return points


def run_points(scenario: Scenario, fixed: tuple, points: Sequence[SweepPoint]
               ) -> list[dict[str, Any]]:
    """Run ``points`` (in a worker) as one lockstep batch
    (:func:`scenarios.runner.run_scenarios`); return their CSV rows (metrics, not yet
    formatted), in the order of ``points``."""
    from scenarios.runner import run_scenarios

    made = [apply_params(scenario, [*fixed, *p.assignments, ("seed", str(p.seed))])
            for p in points]
    results = run_scenarios([s for s, _ in made], [values for _, values in made])
    rows = []
    for p, (s, _), r in zip(points, made, results, strict=True):
        row = {"key": p.key, "scenario": scenario.name, "controller": s.controller,
               "replicate": p.replicate, "seed": p.seed}
        row.update(dict(p.assignments))
        row.update({k: r.metrics[k] for k in METRIC_NAMES})
        rows.append(row)
    return rows


def split_batches(points: Sequence[SweepPoint], jobs: int, batch_size: int
                  ) -> list[list[SweepPoint]]:
    """``points`` cut, in order, into the fewest batches of at most ``batch_size`` whose
    number is a multiple of ``jobs`` (so every worker gets as many), sizes differing by at
    most one.

    Few, large batches: a lockstep step costs the controller and the batch core nearly the
    same whatever the number of chairs, so a batch cut in two costs that twice.
    """
    n = len(points)
    if n == 0:
        return []
    count = max(jobs, -(-n // batch_size))
    count = min(n, -(-count // jobs) * jobs)
    size, extra = divmod(n, count)
    out, at = [], 0
    for k in range(count):
        end = at + size + (1 if k < extra else 0)
        out.append(list(points[at:end]))
        at = end
    return out


def check_batch_size(batch_size: Any) -> int:
    """``batch_size`` if it is an integer ≥ 1, else ConfigError on ``--batch-size``."""
    if isinstance(batch_size, bool) or not isinstance(batch_size, int) or batch_size < 1:
        raise ConfigError("--batch-size", batch_size, "an integer ≥ 1")
    return int(batch_size)


def _cell(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)
    return str(v)


class ResultsFile:
    """``results.csv``: append one row at a time (flush + fsync), remember the keys present."""

    def __init__(self, path: Path, columns: Sequence[str]) -> None:
        self.path = path
        self.columns = list(columns)
        self.rows: list[dict[str, str]] = []
        if path.exists():
            text = path.read_text(encoding="utf-8")
            if text and not text.endswith("\n"):  # a torn last line: drop it, it is re-run
                text = text[: text.rfind("\n") + 1]
                path.write_text(text, encoding="utf-8")
            reader = csv.DictReader(io.StringIO(text))
            if reader.fieldnames is not None and list(reader.fieldnames) != self.columns:
                raise ConfigError(str(path), "columns " + ",".join(reader.fieldnames),
                                  "the columns of this sweep (use another --out)")
            self.rows = [r for r in reader if r.get("key")]
        self.keys = {r["key"] for r in self.rows}
        new = not path.exists() or path.stat().st_size == 0
        self._fh = path.open("a", encoding="utf-8", newline="")
        self._writer = csv.DictWriter(self._fh, fieldnames=self.columns, lineterminator="\n")
        if new:
            self._writer.writeheader()
            self._sync()

    def _sync(self) -> None:
        self._fh.flush()
        os.fsync(self._fh.fileno())

    def append(self, row: dict[str, Any]) -> dict[str, str]:
        """Write one row and make it durable; return it as strings."""
        cells = {c: _cell(row.get(c)) for c in self.columns}
        self._writer.writerow(cells)
        self._sync()
        self.rows.append(cells)
        self.keys.add(cells["key"])
        return cells

    def close(self) -> None:
        """Close the file."""
        self._fh.close()


def claim_folder(out_dir: Path, resolved: Scenario) -> None:
    """Make ``out_dir`` the folder of a sweep of ``resolved`` (the base scenario after
    ``--set``, before the grid): create it and :data:`SWEEP_FILE`, or check that the folder
    already belongs to the same base scenario.

    Raises:
        ConfigError: the folder holds a sweep of another base scenario, or results without
            :data:`SWEEP_FILE` (its base unknown); names the folder, says to use a new --out.
        OSError: the folder cannot be created (e.g. a file is in the way).
    """
    digest = scenario_hash(resolved)
    ident = {"scenario": resolved.name, "scenario_hash": digest,
             "resolved_scenario": _identity(resolved)}
    path = out_dir / SWEEP_FILE
    if path.exists():
        try:
            old = json.loads(path.read_text(encoding="utf-8"))
            old_hash, old_name = old["scenario_hash"], old["scenario"]
        except (ValueError, KeyError, TypeError):
            old_hash = old_name = "?"
        if old_hash != digest:
            raise ConfigError(str(out_dir), f"a sweep of {old_name} (scenario hash {old_hash})",
                              f"the same base scenario, --set and --controller to resume it "
                              f"(this sweep: {resolved.name}, hash {digest}); use a new --out")
        return
    results = out_dir / RESULTS_FILE
    if results.exists() and results.stat().st_size > 0:
        raise ConfigError(str(out_dir), f"{RESULTS_FILE} without {SWEEP_FILE}",
                          "a folder whose base scenario is known; use a new --out")
    out_dir.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".json.tmp")
    text = json.dumps(ident, indent=2, sort_keys=True, default=str)
    tmp.write_text(text + "\n", encoding="utf-8")
    os.replace(tmp, path)


def run_sweep(scenario: Scenario, grid: Sequence[tuple[str, Sequence[str]]], out_dir: Path, *,
              seeds: int = 1, base_seed: int | None = None, fixed: Sequence[tuple[str, str]] = (),
              jobs: int = 1, batch_size: int = DEFAULT_BATCH_SIZE,
              executor: Executor | None = None, progress: bool = False,
              on_row: Callable[[dict[str, str]], None] | None = None) -> list[dict[str, str]]:
    """Run (or resume) a sweep; return every row of the sweep, in plan order.

    Args:
        scenario: the base scenario.
        grid: ``[(name, [text, ...]), ...]`` (see :func:`parse_grid`).
        out_dir: folder of ``results.csv`` and ``sweep.json`` (created; see
            :func:`claim_folder`).
        seeds: seed replicates per grid point.
        base_seed: base seed (default: the scenario's seed).
        fixed: ``--set`` assignments for every run.
        jobs: worker processes when no ``executor`` is given (1: in this process); with an
            executor, the number of its workers the batches are cut for.
        batch_size: most runs stepped together in one batch (:func:`split_batches`),
            integer ≥ 1; the rows are the same whatever it is.
        executor: any ``concurrent.futures.Executor`` (not shut down here).
        progress: show a tqdm progress bar.
        on_row: called after each row is written (tests use it to interrupt a sweep).
    """
    batch_size = check_batch_size(batch_size)
    base = scenario.seed if base_seed is None else base_seed
    points = plan_sweep(scenario, grid, seeds, base, fixed)
    out_dir = Path(out_dir)
    claim_folder(out_dir, apply_params(scenario, fixed)[0])
    columns = [*ID_COLUMNS, *(g[0] for g in grid), *METRIC_NAMES]
    results = ResultsFile(out_dir / RESULTS_FILE, columns)
    todo = [p for p in points if p.key not in results.keys]
    fixed = tuple(fixed)
    batches = split_batches(todo, int(jobs), batch_size)
    bar = None
    own = None
    futures = []
    try:
        if todo and (executor is not None or jobs > 1):
            if executor is None:
                own = executor = process_pool(min(int(jobs), len(batches)),
                                              modules=SWEEP_WORKER_MODULES)
            # Submit before the progress bar starts its monitor thread: a fork pool forks
            # its workers at the first submit (see scenarios.pool).
            futures = [executor.submit(run_points, scenario, fixed, b) for b in batches]
        if progress:
            from tqdm import tqdm

            bar = tqdm(total=len(points), initial=len(points) - len(todo), unit="run",
                       desc=scenario.name)

        def done(row: dict[str, Any]) -> None:
            cells = results.append(row)
            if bar is not None:
                bar.update(1)
            if on_row is not None:
                on_row(cells)

        if not futures:
            with blas_thread_limit(1):  # as in the pool's workers (scenarios.blas_threads)
                for b in batches:
                    for row in run_points(scenario, fixed, b):
                        done(row)
        else:
            try:
                for f in as_completed(futures):
                    for row in f.result():
                        done(row)
            except BaseException:
                for f in futures:
                    f.cancel()
                raise
    finally:
        if own is not None:
            own.shutdown(wait=True, cancel_futures=True)
        if bar is not None:
            bar.close()
        results.close()
    order = {p.key: p.index for p in points}
    return sorted((r for r in results.rows if r["key"] in order), key=lambda r: order[r["key"]])


def summarize(rows: Sequence[dict[str, str]], grid_names: Sequence[str],
              metrics: Sequence[str]) -> list[dict[str, Any]]:
    """Mean of each metric per grid point over its seeds (``tipped``: the fraction tipped).

    Empty cells (``None`` metrics) are left out of the mean; all empty → None.
    """
    groups: dict[tuple, list[dict[str, str]]] = {}
    for r in rows:
        groups.setdefault(tuple(r[g] for g in grid_names), []).append(r)
    out = []
    for combo, rs in groups.items():
        entry: dict[str, Any] = dict(zip(grid_names, combo, strict=True))
        entry["runs"] = len(rs)
        for m in metrics:
            vals = [r[m] for r in rs if r[m] != ""]
            if m == "physics_error":
                entry[m] = ";".join(sorted(set(vals))) or None
                continue
            nums = [1.0 if v == "true" else 0.0 if v == "false" else float(v) for v in vals]
            entry[m] = float(np.mean(nums)) if nums else None
        out.append(entry)
    return out


def format_table(summary: Sequence[dict[str, Any]], columns: Sequence[str]) -> str:
    """A Markdown table of ``summary`` (numbers to 4 significant digits)."""
    def fmt(v: Any) -> str:
        if v is None:
            return "—"
        if isinstance(v, float):
            return f"{v:.4g}"
        return str(v)
    lines = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    lines += ["| " + " | ".join(fmt(e.get(c)) for c in columns) + " |" for e in summary]
    return "\n".join(lines)
