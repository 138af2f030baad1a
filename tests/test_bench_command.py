"""The ``bench`` sub-command: parser, leaderboard files, determinism over --jobs."""

from __future__ import annotations

import argparse
import csv

import pytest

from scenarios import bench_command
from scenarios.leaderboard import CSV_COLUMNS
from wheelchair_env.tasks import TASK_IDS

TASKS = ["WheelchairTipOver-v0", "WheelchairDescent-v0"]
STEPS = "60"
"""Steps per bench episode in these tests (0.06 s): the harness, not the physics, is tested."""


def _parse(argv):
    parser = argparse.ArgumentParser(prog="wheelchair-testbed")
    sub = parser.add_subparsers(dest="command", required=True)
    bench_command.add_parser(sub)
    return parser.parse_args(argv)


def test_parser_defaults_are_every_task_and_every_baseline():
    """Asserts that bare `bench` runs all six tasks and the four baselines."""
    args = _parse(["bench"])
    assert args.tasks == list(TASK_IDS)
    assert args.policies == ["none", "conventional", "paper", "random"]
    assert args.episodes == bench_command.DEFAULT_EPISODES and args.jobs == 1
    assert args.func is bench_command.run


def test_run_writes_markdown_and_csv_leaderboards(tmp_path, capsys):
    """Asserts that run() writes leaderboard.md/.csv/episodes.csv with one row per pair."""
    args = _parse(["bench", "--tasks", *TASKS, "--policies", "none", "random", "--episodes",
                   "2", "--max-episode-steps", STEPS, "--out", str(tmp_path)])
    assert bench_command.run(args) == 0
    with open(tmp_path / "leaderboard.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert tuple(rows[0]) == CSV_COLUMNS
    assert {(r["env_id"], r["policy"]) for r in rows} == {
        (t, p) for t in TASKS for p in ("none", "random")}
    assert all(r["episodes"] == "2" for r in rows)
    md = (tmp_path / "leaderboard.md").read_text()
    for t in TASKS:
        assert f"### {t}" in md
    assert md.count("| 1 |") == 2  # one ranked table per task
    with open(tmp_path / "episodes.csv", newline="") as f:
        assert len(list(csv.DictReader(f))) == 2 * 2 * 2
    assert "wrote" in capsys.readouterr().out


def test_leaderboard_is_the_same_with_any_jobs_and_batch_size(tmp_path):
    """Asserts that --jobs 2 and --batch-size 1 write byte-identical CSVs to --jobs 1 with
    the default batch size."""
    out = {}
    for jobs, batch in (("1", "16"), ("2", "16"), ("1", "1")):
        folder = tmp_path / f"{jobs}-{batch}"
        args = _parse(["bench", "--tasks", TASKS[0], "--policies", "random", "paper",
                       "--episodes", "2", "--max-episode-steps", STEPS, "--jobs", jobs,
                       "--batch-size", batch, "--out", str(folder)])
        assert bench_command.run(args) == 0
        out[jobs, batch] = ((folder / "leaderboard.csv").read_text(),
                            (folder / "episodes.csv").read_text())
    assert out["1", "16"] == out["2", "16"] == out["1", "1"]


def test_a_batch_size_of_zero_exits_with_status_2_naming_the_option(tmp_path, capsys):
    """Asserts that --batch-size 0 gives exit status 2 and names --batch-size."""
    args = _parse(["bench", "--batch-size", "0", "--out", str(tmp_path)])
    assert bench_command.run(args) == 2
    assert "--batch-size" in capsys.readouterr().err


def test_unknown_task_exits_with_status_2_and_names_the_choices(tmp_path, capsys):
    """Asserts that a bad task id gives exit status 2 and lists the valid ids."""
    args = _parse(["bench", "--tasks", "WheelchairMoon-v0", "--out", str(tmp_path)])
    assert bench_command.run(args) == 2
    err = capsys.readouterr().err
    assert "WheelchairHillClimb-v0" in err and err.startswith("wheelchair-testbed: error: ")


@pytest.mark.parametrize("extra, needle", [
    (["--seed", "-1"], "--seed = -1"),
    (["--max-episode-steps", "0"], "--max-episode-steps = 0"),
    (["--max-episode-steps", "-5"], "--max-episode-steps = -5"),
    (["--jobs", "0"], "--jobs = 0"),
    (["--episodes", "0"], "--episodes = 0"),
    (["--policies", "none", "paper", "paper"], "--policies = 'paper'"),
    (["--tasks", TASKS[0], TASKS[1], TASKS[0]], "--tasks = 'WheelchairTipOver-v0'"),
])
def test_bad_arguments_exit_2_with_one_line_before_anything_runs(tmp_path, capsys, extra,
                                                                 needle):
    """Asserts that a negative seed, a non-positive step/job/episode count or a task or
    policy given twice (it ran twice and gave two rows of one pair) is one line naming the
    option (wheelchair-testbed: error: --jobs = ...), exit 2, no folder."""
    out = tmp_path / "never"
    args = _parse(["bench", "--tasks", TASKS[0], "--policies", "none", "--episodes", "1",
                   "--max-episode-steps", STEPS, *extra, "--out", str(out)])
    assert bench_command.run(args) == 2
    err = capsys.readouterr().err
    assert err.startswith("wheelchair-testbed: error: ") and needle in err
    assert len(err.strip().splitlines()) == 1 and not out.exists()


def test_an_out_path_under_a_file_exits_2_before_the_bench_runs(tmp_path, capsys):
    """Asserts that --out under an existing file is refused before any episode runs."""
    (tmp_path / "f").write_text("")
    args = _parse(["bench", "--tasks", TASKS[0], "--policies", "none", "--episodes", "1",
                   "--max-episode-steps", STEPS, "--out", str(tmp_path / "f" / "b")])
    assert bench_command.run(args) == 2
    assert "--out" in capsys.readouterr().err


def test_an_out_folder_whose_leaderboard_name_is_taken_by_a_folder_exits_2_first(tmp_path,
                                                                               capsys):
    """Asserts that --out whose leaderboard.csv is a folder is refused before any episode
    runs and nothing is written (it failed after the run, with leaderboard.md replaced and
    an older episodes.csv kept beside it)."""
    (tmp_path / "leaderboard.csv").mkdir()
    (tmp_path / "episodes.csv").write_text("old\n")
    args = _parse(["bench", "--tasks", TASKS[0], "--policies", "none", "--episodes", "1",
                   "--max-episode-steps", STEPS, "--out", str(tmp_path)])
    assert bench_command.run(args) == 2
    err = capsys.readouterr().err
    assert "--out" in err and "leaderboard.csv" in err and len(err.strip().splitlines()) == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["episodes.csv", "leaderboard.csv"]
    assert (tmp_path / "episodes.csv").read_text() == "old\n"


def test_an_empty_out_is_refused(tmp_path, capsys, monkeypatch):
    """Asserts that --out "" is an error (it wrote the leaderboard into the working folder)."""
    monkeypatch.chdir(tmp_path)
    args = _parse(["bench", "--tasks", TASKS[0], "--policies", "none", "--episodes", "1",
                   "--max-episode-steps", STEPS, "--out", ""])
    assert bench_command.run(args) == 2
    assert "--out = ''" in capsys.readouterr().err and not list(tmp_path.iterdir())


def test_a_failed_write_keeps_the_earlier_leaderboard_whole(tmp_path, monkeypatch):
    """Asserts that when writing fails part-way the three files of an earlier bench are left
    as they were and no temporary file remains (they were replaced one after another)."""
    from scenarios import leaderboard

    args = _parse(["bench", "--tasks", TASKS[0], "--policies", "none", "--episodes", "1",
                   "--max-episode-steps", STEPS, "--out", str(tmp_path)])
    assert bench_command.run(args) == 0
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    assert sorted(before) == ["episodes.csv", "leaderboard.csv", "leaderboard.md"]

    def fail(results):
        raise OSError("disk full")

    monkeypatch.setattr(leaderboard, "episodes_csv", fail)
    args = _parse(["bench", "--tasks", TASKS[0], "--policies", "random", "--episodes", "1",
                   "--max-episode-steps", STEPS, "--out", str(tmp_path)])
    with pytest.raises(OSError, match="disk full"):
        bench_command.run(args)
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == before


def test_leaderboard_files_get_the_umask_mode_and_a_symlinked_file_keeps_its_link(tmp_path):
    """Asserts that the files are created as open() creates them (0644 under umask 022; the
    temporary-file writing made them 0600) and that a symlinked leaderboard.md has its target
    replaced, the link kept (as writing through it did)."""
    import os

    from scenarios.evaluation import evaluate
    from scenarios.leaderboard import write_leaderboard

    results = [evaluate("none", TASKS[0], episodes=1, max_episode_steps=int(STEPS))]
    target = tmp_path / "kept" / "board.md"
    target.parent.mkdir()
    target.write_text("old\n")
    out = tmp_path / "out"
    out.mkdir()
    (out / "leaderboard.md").symlink_to(target)
    old_mask = os.umask(0o022)
    try:
        paths = write_leaderboard(results, out)
    finally:
        os.umask(old_mask)
    assert (out / "leaderboard.md").is_symlink() and "### " in target.read_text()
    for p in paths.values():
        assert p.stat().st_mode & 0o777 == 0o644, p
    assert sorted(q.name for q in out.iterdir()) == ["episodes.csv", "leaderboard.csv",
                                                     "leaderboard.md"]


@pytest.mark.filterwarnings("ignore:invalid value encountered:RuntimeWarning")  # std of inf
def test_a_row_with_a_non_finite_mean_return_comes_last_unranked():
    """Asserts that NaN and inf mean returns sort after every finite one and show no rank
    (a NaN in the sort left the rows in input order: 1 ranked above 2 and 3)."""
    from scenarios.evaluation import EpisodeResult, EvaluationResult
    from scenarios.leaderboard import rows, to_markdown
    from wheelchair_env.tasks.episode_stats import EPISODE_METRICS

    def result(policy, ret):
        ep = EpisodeResult(seed=0, episode_return=ret, length=1, success=True,
                           terminated=False, metrics=dict.fromkeys(EPISODE_METRICS, 0.0))
        return EvaluationResult(env_id="T-v0", policy=policy, seed=0, episodes=(ep,))

    got = rows([result(p, r) for p, r in [("a", 1.0), ("b", float("nan")), ("c", 2.0),
                                          ("d", 0.5), ("e", float("inf")), ("f", 3.0)]])
    assert [r["policy"] for r in got] == ["f", "c", "a", "d", "b", "e"]
    ranks = [line.split("|")[1].strip() for line in to_markdown(got).splitlines()
             if line.startswith("| ") and "`" in line]
    assert ranks == ["1", "2", "3", "4", "–", "–"]


def _row(policy: str, mean: float) -> dict:
    return {"env_id": "T-v0", "policy": policy, "return_mean": mean, "return_std": 0.0,
            "success_rate": 0.0, "tip_rate": 0.0, "rider_work_j_mean": 0.0,
            "rollback_m_mean": 0.0, "abs_heading_drift_rad_mean": 0.0,
            "max_speed_m_s_mean": 0.0, "distance_m_mean": 0.0}


def test_equal_mean_returns_share_a_rank_and_the_std_is_labelled():
    """Asserts ranks 1, 2, 2, 4 for returns 3, 1, 1, 0 and that the column says which std."""
    from scenarios.leaderboard import to_markdown

    md = to_markdown([_row("a", 3.0), _row("b", 1.0), _row("c", 1.0), _row("d", 0.0)])
    ranks = [line.split("|")[1].strip() for line in md.splitlines() if line.startswith("| ")
             and "`" in line]
    assert ranks == ["1", "2", "2", "4"]
    assert "population std" in md
