"""Tests of sweeps: seeds, --jobs invariance, resume after an interruption, Dask executor."""

from __future__ import annotations

import csv

import pytest

from scenarios.library import load
from scenarios.sweep import RESULTS_FILE, derive_seed, plan_sweep, run_sweep
from wheelchair_env.errors import ConfigError

GRID = [("beta", ["0.5", "3"])]
FIXED = [("duration_s", "0.2")]
"""0.2 s per run: the push starts at 0.5 s, so this only checks bookkeeping, fast (4 runs)."""
SEEDS = 2


def _sweep(out, **kw):
    return run_sweep(load("tip-over"), GRID, out, seeds=SEEDS, fixed=FIXED, **kw)


def _file_rows(out):
    with (out / RESULTS_FILE).open(newline="") as fh:
        return list(csv.DictReader(fh))


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """An uninterrupted in-process sweep."""
    return _sweep(tmp_path_factory.mktemp("ref"))


def test_seeds_depend_only_on_base_seed_and_replicate():
    """Asserts that each run's seed is derived from (base seed, replicate) alone."""
    plan = plan_sweep(load("tip-over"), GRID, 3, 11, FIXED)
    assert [p.seed for p in plan] == [derive_seed(11, j) for j in range(3)] * 2
    assert len({p.key for p in plan}) == 6
    assert derive_seed(11, 0) != derive_seed(12, 0)


def test_an_invalid_grid_value_fails_before_any_run(tmp_path):
    """Asserts that a bad grid value raises before results.csv exists."""
    with pytest.raises(ConfigError, match="beta"):
        run_sweep(load("tip-over"), [("beta", ["1", "-4"])], tmp_path / "x", fixed=FIXED)
    assert not (tmp_path / "x").exists()


def test_jobs_2_gives_the_same_rows_as_jobs_1(tmp_path, reference):
    """Asserts that results do not depend on the number of worker processes."""
    rows = _sweep(tmp_path, jobs=2)
    assert rows == reference
    assert len(reference) == 4 and len(_file_rows(tmp_path)) == 4


def test_a_progress_bar_on_two_workers_gives_the_same_rows(tmp_path, reference, capsys):
    """Asserts that --progress with 2 workers (bar started after the fork) changes no row."""
    rows = _sweep(tmp_path, jobs=2, progress=True)
    assert rows == reference
    assert "4/4" in capsys.readouterr().err


def test_an_interrupted_sweep_resumes_to_the_uninterrupted_result(tmp_path, reference):
    """Asserts that stopping after 1 row, then re-running, gives complete unique equal rows."""
    class StopError(Exception):
        pass

    def stop_after_one(row):
        raise StopError

    with pytest.raises(StopError):
        _sweep(tmp_path, on_row=stop_after_one)
    assert len(_file_rows(tmp_path)) == 1
    ran = []
    rows = _sweep(tmp_path, on_row=ran.append)
    assert len(ran) == 3  # only the missing runs were run again
    on_disk = _file_rows(tmp_path)
    assert len({r["key"] for r in on_disk}) == len(on_disk) == 4
    assert rows == reference


def test_a_torn_last_line_is_dropped_and_rerun(tmp_path, reference):
    """Asserts that a crash mid-write (no final newline) loses only that row."""
    _sweep(tmp_path)
    path = tmp_path / RESULTS_FILE
    text = path.read_text()
    lines = text.splitlines(keepends=True)
    path.write_text("".join(lines[:-1]) + lines[-1][:25])  # last row cut in the middle
    ran = []
    rows = _sweep(tmp_path, on_row=ran.append)
    assert len(ran) == 1 and rows == reference
    assert path.read_text().count("\n") == 5  # header + 4 rows


def test_a_dask_cluster_gives_the_same_rows_as_the_process_pool(tmp_path, reference):
    """Asserts that the sweep on a Dask LocalCluster executor equals the in-process run."""
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        rows = _sweep(tmp_path, executor=client.get_executor())
    assert rows == reference
