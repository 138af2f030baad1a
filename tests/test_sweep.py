"""Tests of sweeps: seeds, --jobs invariance, resume after an interruption, Dask executor."""

from __future__ import annotations

import csv
import json
import re

import pytest

from scenarios.library import load
from scenarios.params import apply_params
from scenarios.sweep import (
    RESULTS_FILE,
    SWEEP_FILE,
    derive_seed,
    plan_sweep,
    run_sweep,
    scenario_hash,
    split_batches,
)
from wheelchair_core.errors import ConfigError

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


def test_rows_are_the_same_whatever_the_batch_size_and_the_jobs(tmp_path):
    """Asserts that a sweep whose runs differ in length and controller spec gives the same
    rows, to the last digit, in batches of 1, of 3 and all in one, on 1 and on 2 workers."""
    grid = [("duration_s", ["0.05", "0.12"]), ("beta", ["0.5", "3"])]  # both β in a batch
    scenario = load("tip-over")
    runs = {}
    for jobs in (1, 2):
        for size in (1, 3, 4):
            runs[jobs, size] = run_sweep(scenario, grid, tmp_path / f"j{jobs}b{size}",
                                         jobs=jobs, batch_size=size)
    first = runs[1, 1]
    assert len(first) == 4 and len({r["simulated_s"] for r in first}) == 2
    for rows in runs.values():
        assert rows == first


def test_a_batch_size_below_one_is_refused_before_the_folder_exists(tmp_path):
    """Asserts that --batch-size 0 raises ConfigError naming --batch-size, writing nothing."""
    with pytest.raises(ConfigError, match=r"^--batch-size = 0 .*integer ≥ 1"):
        _sweep(tmp_path / "x", batch_size=0)
    assert not (tmp_path / "x").exists()


def test_batches_are_cut_in_plan_order_at_most_batch_size_and_as_many_per_worker():
    """Asserts that split_batches keeps the plan order, respects the batch size, gives every
    worker as many batches and cuts them to sizes that differ by at most one."""
    plan = plan_sweep(load("tip-over"), GRID, 5, 0, FIXED)  # 10 points
    for jobs, size, lengths in ((1, 32, [10]), (1, 4, [4, 3, 3]), (2, 32, [5, 5]),
                                (2, 3, [3, 3, 2, 2]), (4, 32, [3, 3, 2, 2]), (16, 32, [1] * 10)):
        batches = split_batches(plan, jobs, size)
        assert [len(b) for b in batches] == lengths
        assert [p for b in batches for p in b] == plan
    assert split_batches([], 2, 4) == []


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


@pytest.mark.parametrize("grid, fixed, message", [
    ([("seed", ["1", "2"])], FIXED, r"^--grid seed .*--seed S .*--seeds N"),
    ([("controller", ["none", "paper"])], FIXED, r"^--grid controller .*ID columns"),
    ([("key", ["1"])], FIXED, r"^--grid key "),
    (GRID, [*FIXED, ("seed", "7")], r"^--set seed = '7' .*--seed S"),
    ([("beta", ["1", "2", "1.0"])], FIXED, r"^--grid beta = '1.0' .*each value once.*'1'"),
    ([("gravity", ["on", "true"])], FIXED, r"^--grid gravity = 'true' .*each value once"),
])
def test_seed_id_column_names_and_repeated_values_are_refused_before_any_run(tmp_path, grid,
                                                                             fixed, message):
    """Asserts that a grid over seed (applied, then overwritten by the replicate's seed: it was
    silently ignored and gave the CSV two seed columns), over an ID column, --set seed (the
    base seed is --seed) and a value given twice (run and counted twice) raise ConfigError
    before the folder exists."""
    with pytest.raises(ConfigError, match=message):
        run_sweep(load("tip-over"), grid, tmp_path / "x", fixed=fixed)
    assert not (tmp_path / "x").exists()


@pytest.mark.parametrize("seed", [-1, 2**32, True])
def test_a_base_seed_outside_32_bits_is_refused(seed):
    """Asserts that base seeds outside [0, 2³² − 1] (or a bool) raise ConfigError on --seed."""
    with pytest.raises(ConfigError, match=r"^--seed .*0 to 4294967295"):
        plan_sweep(load("tip-over"), GRID, 1, seed, FIXED)


def test_a_sweep_folder_refuses_a_different_base_scenario(tmp_path):
    """Asserts that resuming with another --set, another controller or an edited scenario file
    is refused naming the folder (it reused the stale rows: the key had no scenario contents),
    that the same sweep still resumes, and that the folder records the resolved scenario."""
    out = tmp_path / "s"
    grid = [("rise_time_constant_s", ["0.1"])]  # a name both paper and conventional take
    scn = load("tip-over")
    run_sweep(scn, grid, out, fixed=FIXED)
    ident = json.loads((out / SWEEP_FILE).read_text())
    assert ident["scenario"] == "tip-over" and ident["resolved_scenario"]["duration_s"] == 0.2
    assert ident["scenario_hash"] == scenario_hash(apply_params(scn, FIXED)[0])
    before = (out / RESULTS_FILE).read_text()
    for changed, fixed in ((scn, [*FIXED, ("rider_mass_kg", "90")]),
                           (scn, [("controller", "conventional"), *FIXED]),
                           (scn.replace(terrain_params={"friction": 0.5}), FIXED)):
        with pytest.raises(ConfigError,
                           match=rf"^{re.escape(str(out))} = 'a sweep of tip-over .*new --out"):
            run_sweep(changed, grid, out, fixed=fixed)
    assert (out / RESULTS_FILE).read_text() == before
    ran = []
    run_sweep(scn.replace(description="reworded", metrics=("tipped",)), grid, out,
              fixed=FIXED, on_row=ran.append)
    assert ran == []  # what is only printed does not change the identity


def test_a_results_file_of_unknown_origin_is_not_resumed(tmp_path):
    """Asserts that a folder with results.csv but no sweep.json is refused, not reused."""
    (tmp_path / RESULTS_FILE).write_text("key\n")
    with pytest.raises(ConfigError, match=r"results\.csv without sweep\.json"):
        run_sweep(load("tip-over"), GRID, tmp_path, fixed=FIXED)
