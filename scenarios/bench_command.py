"""``wheelchair-testbed bench``: every baseline on every task, written as a leaderboard.

``scenarios/cli.py`` imports this module lazily and calls :func:`add_parser` and :func:`run`;
``python -m scenarios.bench_command ...`` runs it alone.

    wheelchair-testbed bench [--tasks ID ...] [--policies NAME ...] [--episodes N]
                             [--seed S] [--jobs N] [--batch-size N] [--max-episode-steps N]
                             [--out DIR]

The episodes of each (task, policy) run in lockstep batches of up to ``--batch-size`` in the
task's native vector env, and the batches go into one pool of ``--jobs`` warm processes,
longest first, each process reusing its envs (``scenarios.evaluation.run_units``); episode
``i`` of every task uses seed ``S + i``, so the leaderboard depends on neither ``--jobs`` nor
``--batch-size`` (byte-identical files, tested).
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence

from scenarios.eval_policies import BASELINES
from scenarios.evaluation import (
    DEFAULT_BATCH_SIZE,
    MAX_BATCH_SIZE,
    MAX_EPISODE_STEPS,
    MAX_EPISODES,
    MAX_JOBS,
    MAX_SEED,
    EvaluationResult,
    run_units,
)
from scenarios.leaderboard import LEADERBOARD_FILES, rows, to_markdown, write_leaderboard
from scenarios.paths import check_output_dir, check_output_file
from wheelchair_core.errors import ConfigError, check_choice, check_int
from wheelchair_env.tasks.specs import TASK_IDS

PROG = "wheelchair-testbed"
"""The program name errors start with (as ``scenarios.cli``'s)."""

DEFAULT_EPISODES = 5
"""Episodes per (task, policy) by default: enough to see the spread of the randomised starts,
short enough for a laptop (the full default bench is ~5 min on one core)."""

DEFAULT_OUT = "out/bench"
"""Default output folder."""


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Add the ``bench`` sub-command to an ``argparse`` sub-parsers object."""
    p = subparsers.add_parser(
        "bench", help="run baselines on the benchmark tasks and write a leaderboard",
        description=__doc__.split("\n\n")[0])
    p.add_argument("--tasks", nargs="+", default=list(TASK_IDS), metavar="ID",
                   help="task ids (default: all six)")
    p.add_argument("--policies", nargs="+", default=list(BASELINES), metavar="NAME",
                   help="baselines: " + ", ".join(BASELINES) + " (default: all)")
    p.add_argument("--episodes", type=int, default=DEFAULT_EPISODES,
                   help=f"episodes per task and policy (default {DEFAULT_EPISODES})")
    p.add_argument("--seed", type=int, default=0, help="seed of the first episode (default 0)")
    p.add_argument("--jobs", type=int, default=1, help="worker processes (default 1)")
    p.add_argument("--batch-size", type=int, default=DEFAULT_BATCH_SIZE,
                   help="episodes stepped in lockstep per batch (default "
                        f"{DEFAULT_BATCH_SIZE}; the results do not depend on it)")
    p.add_argument("--max-episode-steps", type=int, default=None,
                   help="episode length in steps for every task, in place of each task's "
                        "own (quick runs; a longer value lengthens the episodes)")
    p.add_argument("--out", default=DEFAULT_OUT, help=f"output folder (default {DEFAULT_OUT})")
    p.set_defaults(func=run)
    return p


CLI_NAMES: dict[str, str] = {
    "tasks": "--tasks", "policies": "--policies", "episodes": "--episodes", "seed": "--seed",
    "jobs": "--jobs", "max_episode_steps": "--max-episode-steps",
    "batch_size": "--batch-size"}
"""The command-line option of each argument of :func:`bench`, for error messages."""

_PY_NAMES: dict[str, str] = {k: k for k in CLI_NAMES}


def check_bench_args(tasks: Sequence[str], policies: Sequence[str], episodes: int, seed: int,
                     jobs: int, max_episode_steps: int | None,
                     names: dict[str, str] = _PY_NAMES,
                     batch_size: int = DEFAULT_BATCH_SIZE) -> None:
    """Validate :func:`bench`'s arguments; ``names`` gives the name each error shows
    (:data:`CLI_NAMES` for the command line).

    Raises:
        ConfigError: an unknown or repeated task or policy (a repeat would be run twice and
            give two rows of one task and policy), or a count out of its range.
    """
    for field, given, choices in (("tasks", list(tasks), TASK_IDS),
                                  ("policies", list(policies), BASELINES)):
        for k, v in enumerate(given):
            check_choice(names[field], v, choices)
            if v in given[:k]:
                raise ConfigError(names[field], v, "each one once (it is given twice)")
        if not given:
            raise ConfigError(names[field], list(given), "at least one of " + ", ".join(choices))
    check_int(names["episodes"], episodes, 1, MAX_EPISODES)
    check_int(names["seed"], seed, 0, MAX_SEED - episodes + 1)  # episode i uses seed + i
    check_int(names["jobs"], jobs, 1, MAX_JOBS)
    check_int(names["batch_size"], batch_size, 1, MAX_BATCH_SIZE)
    if max_episode_steps is not None:
        check_int(names["max_episode_steps"], max_episode_steps, 1, MAX_EPISODE_STEPS)


def bench(tasks: Sequence[str], policies: Sequence[str], episodes: int, seed: int = 0,
          jobs: int = 1, max_episode_steps: int | None = None,
          batch_size: int = DEFAULT_BATCH_SIZE) -> list[EvaluationResult]:
    """Evaluate every policy on every task; results in (task, policy) order.

    Raises:
        ConfigError: see :func:`check_bench_args`.
    """
    tasks, policies = list(tasks), list(policies)
    check_bench_args(tasks, policies, episodes, seed, jobs, max_episode_steps,
                     batch_size=batch_size)
    return _bench(tasks, policies, episodes, seed, jobs, max_episode_steps, batch_size)


def _bench(tasks: list[str], policies: list[str], episodes: int, seed: int, jobs: int,
           max_episode_steps: int | None,
           batch_size: int = DEFAULT_BATCH_SIZE) -> list[EvaluationResult]:
    """:func:`bench` on arguments :func:`check_bench_args` has accepted."""
    keys = [(t, p) for t in tasks for p in policies]
    units = [(p, t, seed + i, max_episode_steps, {}) for t, p in keys for i in range(episodes)]
    done = run_units(units, jobs, batch_size)
    return [EvaluationResult(env_id=t, policy=p, seed=seed,
                             episodes=tuple(done[k * episodes:(k + 1) * episodes]))
            for k, (t, p) in enumerate(keys)]


def run(args: argparse.Namespace) -> int:
    """Run the bench for parsed ``args``; prints the leaderboard; returns the exit status."""
    t0 = time.perf_counter()
    try:
        tasks, policies = list(args.tasks), list(args.policies)
        check_bench_args(tasks, policies, args.episodes, args.seed, args.jobs,
                         args.max_episode_steps, CLI_NAMES, args.batch_size)
        out = check_output_dir("--out", args.out)
        for name in LEADERBOARD_FILES.values():
            check_output_file("--out", out / name)
        results = _bench(tasks, policies, args.episodes, args.seed, args.jobs,
                         args.max_episode_steps, args.batch_size)
    except ConfigError as e:
        print(f"{PROG}: error: {e}", file=sys.stderr)
        return 2
    wall = time.perf_counter() - t0
    steps = "" if args.max_episode_steps is None else f", max {args.max_episode_steps} steps"
    note = (f"{args.episodes} episodes per task and policy (seeds {args.seed}-"
            f"{args.seed + args.episodes - 1}{steps}); `wheelchair-testbed bench`.")
    paths = write_leaderboard(results, args.out, note=note)
    print(to_markdown(rows(results), note=note))
    print(f"wrote {paths['markdown']}, {paths['csv']}, {paths['episodes']} "
          f"in {wall:.1f} s with --jobs {args.jobs}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Stand-alone entry point: ``python -m scenarios.bench_command [options]``."""
    parser = argparse.ArgumentParser(prog="wheelchair-testbed")
    sub = parser.add_subparsers(dest="command", required=True)
    add_parser(sub)
    args = parser.parse_args(["bench", *(sys.argv[1:] if argv is None else argv)])
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
