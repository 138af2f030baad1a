"""Tests of the rerun recorder: the saved .rrd, read back with rerun's own CLI reader."""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
from collections import Counter
from pathlib import Path

import pytest

from scenarios.library import load
from scenarios.params import apply_params
from scenarios.recording import SIGNALS, record_run
from scenarios.runner import run_scenario

BODY_EVERY = 10
_CHUNK = re.compile(r"^Chunk\(\S+\) with (\d+) rows .* - (/\S+) - data columns: \[(.*)\]")


def _rerun_cli() -> str:
    exe = Path(sys.executable).with_name("rerun")
    found = str(exe) if exe.exists() else shutil.which("rerun")
    if not found:
        pytest.skip("rerun CLI not installed")
    return found


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """A 0.6 s tip-over run recorded to an .rrd, and rerun's printout of it."""
    s, v = apply_params(load("tip-over"), [("duration_s", "0.6")])
    result = run_scenario(s, v, body_every=BODY_EVERY)
    path = tmp_path_factory.mktemp("rrd") / "run.rrd"
    record_run(result, path)
    cli = _rerun_cli()
    verify = subprocess.run([cli, "rrd", "verify", str(path)], capture_output=True, text=True,
                            timeout=120)
    printed = subprocess.run([cli, "rrd", "print", str(path)], capture_output=True, text=True,
                             timeout=120)
    rows: Counter = Counter()
    columns: dict[str, set] = {}
    for line in printed.stdout.splitlines():
        m = _CHUNK.match(line)
        if m:
            rows[m[2]] += int(m[1])
            columns.setdefault(m[2], set()).update(m[3].split())
    return result, verify, printed, rows, columns


def test_rerun_verifies_the_saved_file(recorded):
    """Asserts that `rerun rrd verify` accepts the recording."""
    _, verify, printed, _, _ = recorded
    assert verify.returncode == 0, verify.stderr
    assert printed.returncode == 0, printed.stderr


def test_every_signal_has_one_row_per_control_step(recorded):
    """Asserts that each time series entity holds exactly one row per simulated step."""
    result, _, _, rows, columns = recorded
    n = len(result.series["time_s"])
    assert n == 600
    for group, members in SIGNALS.items():
        for name in members:
            path = f"/signals/{group}/{name}"
            assert rows[path] == n + 1, path  # n scalars + 1 static SeriesLines row
            assert "Scalars:scalars" in columns[path]


def test_the_chair_bodies_move_and_the_shapes_are_there(recorded):
    """Asserts body transforms every 10th step, the static geoms and the phase plane."""
    result, _, _, rows, columns = recorded
    m = len(result.body_time_s)
    assert m == 60
    for body in ("frame", "rider", "left_drive_wheel", "right_caster_wheel"):
        assert rows[f"/world/chair/{body}"] == m
        assert "Transform3D:translation" in columns[f"/world/chair/{body}"]
    shapes = [p for p in columns if p.startswith("/world/chair/") and p.count("/") == 4]
    assert len(shapes) == sum(1 for g in result.geoms if g.body != "world")
    assert any(p.startswith("/world/terrain/") for p in columns)
    n = len(result.series["time_s"])
    assert rows["/phase_plane/trajectory"] == n // 10 + 1  # every 10th step + 1 static row
    assert "LineStrips2D:strips" in columns["/phase_plane/separatrix"]


def test_runs_that_differ_in_a_setting_get_different_recording_ids():
    """Asserts two runs of one scenario and seed with another β get different default ids
    (the same id made rerun merge the two files into one recording), and one run twice the
    same id."""
    from scenarios.recording import default_recording_id

    ids = []
    for beta in ("0.5", "3", "3"):
        s, v = apply_params(load("tip-over"), [("duration_s", "0.01"), ("beta", beta)])
        ids.append(default_recording_id(run_scenario(s, v)))
    assert ids[0] != ids[1] and ids[1] == ids[2]
    assert ids[0].startswith("tip-over-0-")


def test_times_are_logged_to_the_nanosecond_rounded_not_truncated():
    """Asserts 1.031 s (1.0309999999999999 in binary) is logged as 1 031 000 000 ns."""
    import numpy as np

    from scenarios.recording import _durations

    assert _durations(np.array([1.031, 0.001]))[0].astype(np.int64) == 1_031_000_000
    assert _durations(np.array([1.031, 0.001]))[1].astype(np.int64) == 1_000_000


def test_record_run_needs_exactly_one_sink(recorded, tmp_path):
    """Asserts a path together with spawn=True is refused (rerun would write an empty file:
    each sink replaces the other), and so is neither."""
    result = recorded[0]
    with pytest.raises(ValueError, match="exactly one"):
        record_run(result, tmp_path / "x.rrd", spawn=True)
    with pytest.raises(ValueError, match="exactly one"):
        record_run(result)
    assert not (tmp_path / "x.rrd").exists()
