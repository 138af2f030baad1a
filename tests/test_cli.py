"""Tests of the ``wheelchair-testbed`` command line (``scenarios.cli:main``, the entry point)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from scenarios.cli import main
from scenarios.metrics import METRIC_NAMES
from wheelchair_core.errors import ConfigError

ROOT = Path(__file__).resolve().parents[1]


def test_list_names_every_builtin_and_the_documented_parameters(capsys):
    """Asserts that `list` shows the scenarios and the --set names of the issue."""
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    for word in ("tip-over", "hold-on-hill", "observer", "beta", "alpha_max", "bd", "jd",
                 "slope_deg", "rider_mass_kg", "lateral", "gravity"):
        assert word in out


def test_run_writes_metrics_json_with_every_metric(tmp_path, capsys):
    """Asserts that `run` writes DIR/metrics.json with all metrics and the --set values."""
    out = tmp_path / "run"
    code = main(["run", "hold-on-hill", "--set", "duration_s=0.5", "--set", "bd=20",
                 "--seed", "7", "--out", str(out)])
    assert code == 0
    m = json.loads((out / "metrics.json").read_text())
    assert set(METRIC_NAMES) <= set(m)
    assert m["params"] == {"duration_s": 0.5, "bd": 20.0, "seed": 7} and m["seed"] == 7
    assert "rollback_m" in capsys.readouterr().out


@pytest.mark.parametrize("argv, needle", [
    (["run", "no-such-scenario"], "no-such-scenario"),
    (["run", "tip-over", "--set", "beta=500"], "beta = 500.0"),
    (["run", "tip-over", "--set", "nonsense=1"], "nonsense"),
    (["run", "tip-over", "--set", "gravity=maybe"], "on or off"),
    (["run", "hill-climb", "--set", "slope_deg=12"], "slope_deg"),
    (["run", "tip-over", "--controller", "none", "--set", "beta=1"], "only with controller"),
    (["sweep", "tip-over", "--grid", "beta=0.5,abc"], "beta"),
    (["sweep", "tip-over", "--grid", "beta"], "--grid"),
    (["run", "tip-over", "--bogus"], "--bogus"),
    (["sweep", "tip-over", "--grid", "seed=1,2"], "--seed S"),
    (["sweep", "tip-over", "--grid", "beta=1", "--set", "seed=7"], "--seed S"),
    (["sweep", "tip-over", "--grid", "beta=1", "--seed", "-1"], "--seed = -1"),
    (["sweep", "tip-over", "--grid", "beta=1,1.0"], "each value once"),
    (["sweep", "tip-over", "--grid", "beta=1", "--jobs", "0"], "--jobs = 0"),
    (["sweep", "tip-over", "--grid", "beta=1", "--batch-size", "0"], "--batch-size = 0"),
    (["sweep", "tip-over", "--grid", "beta=1", "--batch-size", "two"], "--batch-size"),
    (["report", "--jobs", "0"], "--jobs = 0"),
    (["demo", "--jobs", "-2"], "--jobs = -2"),
])
def test_errors_exit_2_with_one_line_and_write_nothing(tmp_path, capsys, argv, needle):
    """Asserts that a bad scenario, name or value exits 2 with one stderr line, no files."""
    out = tmp_path / "never"
    code = main([*argv, "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2
    assert len(err.strip().splitlines()) == 1 and needle in err
    assert not out.exists()


@pytest.mark.parametrize("argv", [
    ["run", "tip-over", "--set", "duration_s=0.05", "--rerun", "{file}/x.rrd", "--out", "{new}"],
    ["run", "tip-over", "--set", "duration_s=0.05", "--out", "{file}"],
    ["run", "tip-over", "--set", "duration_s=0.05", "--out", "{file}/sub"],
    ["sweep", "tip-over", "--grid", "beta=1", "--set", "duration_s=0.05", "--out", "{file}"],
    ["report", "--out", "{file}"],
    ["demo", "--out", "{file}/demo"],
])
def test_an_output_path_under_a_file_exits_2_before_running_and_writes_nothing(tmp_path,
                                                                               capsys, argv):
    """Asserts that --out or --rerun at or under an existing file is one line, exit 2, before
    anything runs or is written (--rerun under a file once gave a traceback after
    metrics.json was written)."""
    file = tmp_path / "a_file"
    file.write_text("keep\n")
    new = tmp_path / "new"
    code = main([a.format(file=file, new=new) for a in argv])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1
    assert err.startswith("wheelchair-testbed: error: --") and str(file) in err
    assert not new.exists() and file.read_text() == "keep\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a_file"]


def test_ctrl_c_in_a_sweep_is_one_line_exit_130_and_the_same_command_resumes(tmp_path, capsys,
                                                                          monkeypatch):
    """Asserts that KeyboardInterrupt after the first row prints one line with the rows kept
    and how to resume, exits 130, and the same command then completes the sweep."""
    import scenarios.sweep as sweep

    real = sweep.run_points
    calls = []

    def interrupted_after_one(*a):
        calls.append(1)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real(*a)

    monkeypatch.setattr(sweep, "run_points", interrupted_after_one)
    out = tmp_path / "s"
    argv = ["sweep", "tip-over", "--grid", "beta=0.5,3", "--set", "duration_s=0.05",
            "--batch-size", "1", "--no-progress", "--out", str(out)]
    assert main(argv) == 130
    err = capsys.readouterr().err
    assert err.strip().splitlines() == [
        f"wheelchair-testbed: interrupted; 1 rows in {out / 'results.csv'}; run the same "
        "command again to resume"]
    monkeypatch.setattr(sweep, "run_points", real)
    assert main(argv) == 0
    assert "2 runs in" in capsys.readouterr().out


def test_the_module_entry_point_runs_as_a_process(tmp_path):
    """Asserts that `python -m scenarios` (same main as the console script) exits 2 on error."""
    r = subprocess.run([sys.executable, "-m", "scenarios", "run", "tip-over", "--set",
                        "rider_mass_kg=500", "--out", str(tmp_path / "x")],
                       cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert r.returncode == 2
    assert r.stderr.strip().splitlines() == [r.stderr.strip()]
    assert "rider_mass_kg = 500.0" in r.stderr and not (tmp_path / "x").exists()


def test_bench_says_not_available_when_its_module_is_missing(monkeypatch, capsys):
    """Asserts that `bench` without scenarios/bench_command.py exits 2 saying so."""
    import scenarios

    monkeypatch.setitem(sys.modules, "scenarios.bench_command", None)
    # An earlier import leaves the submodule as an attribute of the package: hide it too.
    monkeypatch.delattr(scenarios, "bench_command", raising=False)
    assert main(["bench"]) == 2
    assert "not available" in capsys.readouterr().err


def test_demo_writes_tables_figures_and_one_recording(tmp_path):
    """Asserts that `demo` (on a short horizon) writes its tables, figures and the .rrd."""
    out = tmp_path / "demo"
    assert main(["demo", "--out", str(out), "--jobs", "2", "--set", "duration_s=0.3"]) == 0
    for name in ("tip-over_beta.md", "hold-on-hill_bd.csv", "hill-climb_bd.md",
                 "tip-over_phase_plane.png", "hold-on-hill_torques.png", "tip-over.rrd"):
        assert (out / name).stat().st_size > 0
    table = (out / "tip-over_beta.md").read_text()
    assert "conventional α=3" in table and "paper β=3" in table


def test_report_writes_the_four_paper_figures(tmp_path):
    """Asserts that `report` writes the phase-plane, observer, torque and heading figures."""
    out = tmp_path / "report"
    assert main(["report", "--out", str(out), "--jobs", "2", "--set", "duration_s=0.3"]) == 0
    for name in ("phase_plane.png", "observer.png", "torques.png", "heading_cross_slope.png",
                 "report_metrics.md"):
        assert (out / name).stat().st_size > 0


def test_sweep_on_a_dask_scheduler_address_writes_the_rows_of_the_process_pool(tmp_path):
    """Asserts that `sweep --executor dask --address tcp://...` (a LocalCluster scheduler on
    this machine, reached over TCP as a remote one would be) writes the rows of `--jobs 2`."""
    distributed = pytest.importorskip("distributed")
    argv = ["sweep", "tip-over", "--grid", "beta=0.5,3", "--seeds", "2",
            "--set", "duration_s=0.2", "--no-progress"]
    assert main([*argv, "--jobs", "2", "--out", str(tmp_path / "pool")]) == 0
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                                  protocol="tcp", dashboard_address=None) as cluster:
        address = cluster.scheduler_address
        assert address.startswith("tcp://")
        assert main([*argv, "--executor", "dask", "--address", address,
                     "--out", str(tmp_path / "dask")]) == 0
    pool = (tmp_path / "pool" / "results.csv").read_text().splitlines()
    dask = (tmp_path / "dask" / "results.csv").read_text().splitlines()
    assert len(pool) == 5  # header + 2 β values × 2 seeds
    assert sorted(dask) == sorted(pool)


@pytest.mark.skipif(not Path("/proc/self").is_dir(), reason="needs Linux's /proc")
def test_an_out_folder_under_proc_is_refused_before_running():
    """Asserts a folder in which nothing can be written (under /proc, where even root's
    os.access says yes) is a one-line error naming --out, not a failure after the run."""
    from scenarios.paths import check_output_dir

    with pytest.raises(ConfigError, match="--out"):
        check_output_dir("--out", "/proc/no_such_dir/out")


def test_spawn_without_the_viewer_on_path_is_a_one_line_error_before_running(
        capsys, monkeypatch, tmp_path):
    """Asserts `run --spawn` with no `rerun` executable on PATH exits 2 with one line naming
    --spawn and writes nothing (it ran the whole simulation, then died with a traceback)."""
    monkeypatch.setenv("PATH", str(tmp_path))  # an empty folder: no rerun viewer
    out = tmp_path / "out"
    assert main(["run", "tip-over", "--spawn", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--spawn" in err[0]
    assert not out.exists()
