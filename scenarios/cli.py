"""``wheelchair-testbed``: list, run, sweep, report, demo and bench.

Errors (unknown scenario, parameter, or a value out of range; an output path that cannot be
written) print one line naming it and the allowed values, exit with code 2 and write nothing.
Ctrl-C prints one line and exits with code 130 (a sweep says how many rows it kept).
"""

from __future__ import annotations

import argparse
import json
import math
import shutil
import sys
from collections.abc import Sequence
from pathlib import Path

from wheelchair_core.errors import ConfigError

PROG = "wheelchair-testbed"
EXIT_USAGE = 2
EXIT_INTERRUPTED = 130
"""128 + SIGINT, the shell's code for a command stopped by Ctrl-C."""


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (exit code 2)."""

    def error(self, message: str):
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message}\n")


def _fmt(v) -> str:
    if isinstance(v, float):
        return f"{v:.4g}" if math.isfinite(v) else str(v)
    return "null" if v is None else str(v)


def _sets(args) -> list[tuple[str, str]]:
    from scenarios.params import parse_assignment

    pairs = [parse_assignment(t) for t in args.set or []]
    if getattr(args, "controller", None):
        pairs.insert(0, ("controller", args.controller))
    if getattr(args, "seed", None) is not None and args.command == "run":
        pairs.append(("seed", str(args.seed)))
    return pairs


def cmd_list(args) -> int:
    """Print the scenarios and the ``--set`` parameters."""
    from scenarios.library import builtin_names, load
    from scenarios.params import PARAMS

    print("Scenarios:")
    for name in builtin_names():
        s = load(name)
        print(f"  {name:14s} {s.terrain:11s} {s.controller:12s} {s.duration_s:5.1f} s  "
              f"{s.description}")
    print("\nParameters (--set NAME=VALUE, --grid NAME=V1,V2,...):")
    for p in PARAMS:
        print(f"  {p.name:22s} {p.allowed:18s} {p.doc}")
    print("  controller.*, terrain.*, rider.*, chair.*, sensors.*, push.*  any field of that "
          "part (checked by the part)")
    return 0


def _check_jobs(args) -> None:
    if isinstance(args.jobs, bool) or not isinstance(args.jobs, int) or args.jobs < 1:
        raise ConfigError("--jobs", args.jobs, "an integer ≥ 1")


def cmd_run(args) -> int:
    """Run one scenario; write DIR/metrics.json (and an .rrd); print a summary."""
    from scenarios.library import load
    from scenarios.params import apply_params
    from scenarios.paths import check_output_dir, check_output_file
    from scenarios.runner import run_scenario

    scenario, values = apply_params(load(args.scenario), _sets(args))
    out = check_output_dir("--out", args.out or Path("out") / scenario.name)
    check_output_file("--out", out / "metrics.json")
    if args.rerun is not None:
        check_output_file("--rerun", args.rerun)
    if args.spawn and shutil.which("rerun") is None:  # what rerun's spawn() looks for
        raise ConfigError("--spawn", True, "the rerun viewer on PATH (activate the venv the "
                          "package is in, or save with --rerun FILE.rrd and open it later "
                          "with `rerun FILE.rrd`)")
    record = args.rerun is not None or args.spawn
    # builds the chair first: what only the compiled chair can check (slope vs stability)
    # fails before any step, and nothing has been written yet
    result = run_scenario(scenario, values, body_every=10 if record else 0)
    out.mkdir(parents=True, exist_ok=True)
    if args.rerun is not None:
        Path(args.rerun).parent.mkdir(parents=True, exist_ok=True)
    (out / "metrics.json").write_text(json.dumps(result.metrics, indent=2) + "\n",
                                      encoding="utf-8")
    if record:
        from scenarios.recording import record_run

        record_run(result, args.rerun, spawn=args.spawn)
    m = result.metrics
    print(f"{scenario.name} · controller {scenario.controller} · seed {scenario.seed}"
          + (" · " + " ".join(f"{k}={v}" for k, v in values.items()) if values else ""))
    for k in scenario.metrics:
        print(f"  {k:30s} {_fmt(m[k])}")
    print(f"wrote {out / 'metrics.json'}" + (f" and {args.rerun}" if args.rerun else ""))
    return 0


def _executor(args):
    if args.executor == "dask":
        if not args.address:
            raise ConfigError("--address", None, "tcp://HOST:PORT of a Dask scheduler "
                              "with --executor dask")
        try:
            from distributed import Client
        except ImportError:
            raise ConfigError("--executor", "dask", "installed dask[distributed] "
                              "(pip install 'wheelchair-testbed[dask]')") from None
        client = Client(args.address)
        return client, client.get_executor()
    return None, None


def cmd_sweep(args) -> int:
    """Run a grid × seeds sweep; append to DIR/results.csv; print the table; write plots."""
    from scenarios.figures import sweep_figures
    from scenarios.library import load
    from scenarios.paths import check_output_dir
    from scenarios.sweep import (
        RESULTS_FILE,
        check_batch_size,
        format_table,
        parse_grid,
        plan_sweep,
        run_sweep,
        summarize,
    )

    base = load(args.scenario)
    grid = parse_grid(args.grid)
    fixed = _sets(args)
    _check_jobs(args)
    check_batch_size(args.batch_size)
    seed = base.seed if args.seed is None else args.seed
    plan_sweep(base, grid, args.seeds, seed, fixed)  # validate every point before writing
    out = check_output_dir("--out", args.out)
    client, executor = _executor(args)
    try:
        rows = run_sweep(base, grid, out, seeds=args.seeds, base_seed=seed,
                         fixed=fixed, jobs=args.jobs, batch_size=args.batch_size,
                         executor=executor,
                         progress=not args.no_progress)
    except KeyboardInterrupt:
        path = out / RESULTS_FILE
        # Whole lines only (a torn last one is re-run on resume), minus the header.
        n = max(0, path.read_text(encoding="utf-8").count("\n") - 1) if path.is_file() else 0
        print(f"{PROG}: interrupted; {n} rows in {path}; run the same command again to "
              "resume", file=sys.stderr)
        return EXIT_INTERRUPTED
    finally:
        if client is not None:
            client.close()
    names = [g[0] for g in grid]
    summary = summarize(rows, names, base.metrics)
    table = format_table(summary, [*names, "runs", *base.metrics])
    (out / "summary.md").write_text(table + "\n", encoding="utf-8")
    sweep_figures(summary, names, base.metrics, out)
    print(table)
    print(f"{len(rows)} runs in {out / 'results.csv'}")
    return 0


def cmd_report(args) -> int:
    """Regenerate the paper-style figures from fresh runs."""
    from scenarios.paths import check_output_dir
    from scenarios.report import report, validate

    fixed = _sets(args)
    _check_jobs(args)
    validate(fixed)
    check_output_dir("--out", args.out)
    for p in report(Path(args.out), fixed, args.jobs):
        print(f"wrote {p}")
    return 0


def cmd_demo(args) -> int:
    """The headline demo (β on tip-over, Bd on hold-on-hill / hill-climb, one .rrd)."""
    from scenarios.paths import check_output_dir
    from scenarios.report import demo, validate

    fixed = _sets(args)
    _check_jobs(args)
    validate(fixed)
    check_output_dir("--out", args.out)
    tables = demo(Path(args.out), fixed, args.jobs)
    for name, md in tables.items():
        print(f"\n## {name}\n{md}")
    print(f"\nwrote tables, figures and tip-over.rrd to {args.out}")
    return 0


def _add_sets(p: argparse.ArgumentParser) -> None:
    p.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help="change a parameter (see `list`); repeatable")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser (``bench`` is only listed here; see :func:`main`)."""
    from scenarios.sweep import DEFAULT_BATCH_SIZE

    ap = _Parser(prog=PROG, description="Power-assisted wheelchair testbed (Oh, Hata, Hori, "
                 "ACC 2005): scenarios, sweeps, reports.")
    sub = ap.add_subparsers(dest="command", required=True, parser_class=_Parser)
    sub.add_parser("list", help="scenarios and their parameters")
    p = sub.add_parser("run", help="run one scenario, write DIR/metrics.json")
    p.add_argument("scenario", help="built-in name or path to a .toml")
    _add_sets(p)
    p.add_argument("--controller", choices=("none", "conventional", "paper"))
    p.add_argument("--seed", type=int)
    p.add_argument("--out", help="output folder (default out/SCENARIO)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--rerun", metavar="FILE", help="save a rerun recording (.rrd)")
    g.add_argument("--spawn", action="store_true", help="open the rerun viewer")
    p = sub.add_parser("sweep", help="grid × seeds in parallel, resumable results.csv")
    p.add_argument("scenario")
    p.add_argument("--grid", action="append", required=True, metavar="NAME=V1,V2,...")
    _add_sets(p)
    p.add_argument("--controller", choices=("none", "conventional", "paper"))
    p.add_argument("--seeds", type=int, default=1, help="seed replicates per grid point")
    p.add_argument("--seed", type=int, help="base seed (default: the scenario's)")
    p.add_argument("--jobs", type=int, default=1, help="worker processes")
    p.add_argument("--batch-size", type=int, default=DEFAULT_BATCH_SIZE,
                   help="most runs a worker steps together (results do not depend on it)")
    p.add_argument("--executor", choices=("process", "dask"), default="process")
    p.add_argument("--address", help="Dask scheduler, tcp://HOST:PORT (--executor dask)")
    p.add_argument("--out", required=True)
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    for name, helptext, default in (("report", "paper-style figures from fresh runs",
                                     "out/report"),
                                    ("demo", "headline β and Bd comparisons", "out/demo")):
        p = sub.add_parser(name, help=helptext)
        p.add_argument("--out", default=default)
        p.add_argument("--jobs", type=int, default=2)
        _add_sets(p)
    sub.add_parser("bench", help="Gymnasium benchmark suite", add_help=False)
    return ap


def _bench(argv: Sequence[str]) -> int:
    try:
        from scenarios import bench_command
    except ModuleNotFoundError as e:
        if e.name != "scenarios.bench_command":
            raise
        print(f"{PROG}: error: bench: not available (scenarios/bench_command.py is not "
              "installed)", file=sys.stderr)
        return EXIT_USAGE
    ap = _Parser(prog=PROG)
    sub = ap.add_subparsers(dest="command", required=True, parser_class=_Parser)
    bench_command.add_parser(sub)
    return int(bench_command.run(ap.parse_args(list(argv))) or 0)


COMMANDS = {"list": cmd_list, "run": cmd_run, "sweep": cmd_sweep, "report": cmd_report,
            "demo": cmd_demo}


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the exit code (0 ok, 2 usage or configuration error)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        if argv and argv[0] == "bench":
            return _bench(argv)
        args = build_parser().parse_args(argv)
        return COMMANDS[args.command](args)
    except ConfigError as e:
        print(f"{PROG}: error: {e}", file=sys.stderr)
        return EXIT_USAGE
    except OSError as e:  # an output path that went bad after the checks (disk full, ...)
        print(f"{PROG}: error: {e}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except SystemExit as e:  # argparse: --help (0) or a usage error (2)
        return int(e.code or 0) if isinstance(e.code, int) else EXIT_USAGE


if __name__ == "__main__":
    sys.exit(main())
