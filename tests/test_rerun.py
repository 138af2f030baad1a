"""Tests of the rerun recorder: the saved .rrd read back with rerun's own reader."""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest
from rerun.chunk import RrdReader

from scenarios.library import load
from scenarios.params import apply_params
from scenarios.recording import (
    CAMERA,
    CAMERA_OFFSET_M,
    CHAIR_BODY,
    ESTIMATE,
    PANELS,
    REGION_NAMES,
    TRUTH,
    PhaseFrame,
    nice_ticks,
    record_run,
    robust_range,
)
from scenarios.runner import run_scenario

BODY_EVERY = 10
UNIT = re.compile(r"\[[^\]]+\]$")


@dataclass
class Store:
    """One store of an .rrd, per entity: static components, the last row of every component
    (a blueprint's rows sit on its own timeline), temporal row counts and Scalars."""

    static: dict[str, dict[str, list]] = field(default_factory=lambda: defaultdict(dict))
    latest: dict[str, dict[str, list]] = field(default_factory=lambda: defaultdict(dict))
    rows: dict[str, int] = field(default_factory=lambda: defaultdict(int))
    scalars: dict[str, list[float]] = field(default_factory=lambda: defaultdict(list))
    columns: dict[str, set[str]] = field(default_factory=lambda: defaultdict(set))

    @classmethod
    def read(cls, reader: RrdReader, store=None) -> Store:
        """All chunks of ``store`` (default: the recording) gathered per entity path."""
        out = cls()
        for chunk in reader.stream(store=store):
            batch = chunk.to_record_batch()
            path = chunk.entity_path
            names = [n for n in batch.schema.names if ":" in n]
            out.columns[path].update(names)
            for n in names:
                out.latest[path][n] = batch.column(n).to_pylist()[-1]
            if chunk.is_static:
                for n in names:
                    out.static[path][n] = batch.column(n).to_pylist()[0]
            else:
                out.rows[path] += chunk.num_rows
                if "Scalars:scalars" in names:
                    out.scalars[path] += [v[0] for v in batch.column("Scalars:scalars")
                                          .to_pylist()]
        return out

    def component(self, archetype_field: str) -> dict[str, list]:
        """Entity path → the last value of ``archetype_field`` (e.g. ``EyeControls3D:...``)."""
        return {p: c[archetype_field] for p, c in self.latest.items() if archetype_field in c}


def _rgba(rgb: tuple[int, int, int]) -> int:
    return (rgb[0] << 24) | (rgb[1] << 16) | (rgb[2] << 8) | 0xFF


def _rerun_cli() -> str:
    exe = Path(sys.executable).with_name("rerun")
    found = str(exe) if exe.exists() else shutil.which("rerun")
    if not found:
        pytest.skip("rerun CLI not installed")
    return found


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """A 0.6 s tip-over run recorded to an .rrd; its recording and blueprint stores."""
    s, v = apply_params(load("tip-over"), [("duration_s", "0.6")])
    result = run_scenario(s, v, body_every=BODY_EVERY)
    path = tmp_path_factory.mktemp("rrd") / "run.rrd"
    record_run(result, path)
    reader = RrdReader(path)
    return result, path, Store.read(reader), Store.read(reader, reader.blueprints()[0])


def test_rerun_verifies_the_saved_file(recorded):
    """Asserts that `rerun rrd verify` accepts the recording."""
    verify = subprocess.run([_rerun_cli(), "rrd", "verify", str(recorded[1])],
                            capture_output=True, text=True, timeout=120)
    assert verify.returncode == 0, verify.stderr


def test_every_series_has_one_row_per_step_and_a_name_with_its_unit(recorded):
    """Asserts each line holds one scalar per control step and its legend name ends in
    ``[unit]``, the names of a panel all different."""
    result, _, rec, _ = recorded
    n = len(result.series["time_s"])
    assert n == 600
    for panel, members in PANELS.items():
        names = []
        for leaf in members:
            path = f"/signals/{panel}/{leaf}"
            assert rec.rows[path] == n, path
            (name,) = rec.static[path]["SeriesLines:names"]
            assert UNIT.search(name), name
            names.append(name)
        assert len(set(names)) == len(names), panel


def test_the_chair_bodies_move_and_the_shapes_are_there(recorded):
    """Asserts body transforms every 10th step and the static geoms of chair and terrain."""
    result, _, rec, _ = recorded
    m = len(result.body_time_s)
    assert m == 60
    for body in ("frame", "rider", "left_drive_wheel", "right_caster_wheel"):
        assert rec.rows[f"/world/chair/{body}"] == m
        assert "Transform3D:translation" in rec.columns[f"/world/chair/{body}"]
    shapes = [p for p in rec.static if p.startswith("/world/chair/") and p.count("/") == 4]
    assert len(shapes) == sum(1 for g in result.geoms if g.body != "world")
    assert any(p.startswith("/world/terrain/") for p in rec.static)


def test_truth_and_estimate_have_their_documented_distinct_colours(recorded):
    """Asserts every truth line is drawn in TRUTH and every estimate in ESTIMATE, two colours."""
    _, _, rec, _ = recorded
    assert TRUTH != ESTIMATE
    for panel in ("pitch", "pitch_rate", "wheel_speed"):
        assert rec.static[f"/signals/{panel}/truth"]["SeriesLines:colors"] == [_rgba(TRUTH)]
        assert rec.static[f"/signals/{panel}/estimate"]["SeriesLines:colors"] == [
            _rgba(ESTIMATE)]


def test_torques_are_per_wheel_each_in_its_own_colour(recorded):
    """Asserts the left and right panels hold the same five torques, five distinct colours,
    the same colour for a torque in both, and the left one is column 0 of the per-wheel data."""
    result, _, rec, _ = recorded
    assert PANELS["torque_left"].keys() == PANELS["torque_right"].keys()
    colours = {}
    for side in ("left", "right"):
        c = {leaf: rec.static[f"/signals/torque_{side}/{leaf}"]["SeriesLines:colors"][0]
             for leaf in PANELS[f"torque_{side}"]}
        assert len(set(c.values())) == len(c) == 5
        colours[side] = c
    assert colours["left"] == colours["right"]
    push = np.array(rec.scalars["/signals/torque_left/push"])
    np.testing.assert_allclose(push, result.series["push_torque_nm"][:, 0])
    motor = np.array(rec.scalars["/signals/torque_right/motor"])
    np.testing.assert_allclose(motor, result.series["motor_torque_nm"][:, 1])


def test_the_region_is_points_at_its_code_one_entity_per_region(recorded):
    """Asserts the region is drawn as points (no lines), one entity per region named with its
    letter and code, each holding only its own code, all steps covered once per source."""
    result, _, rec, _ = recorded
    for source, key in (("truth", "region"), ("estimate", "ctrl_region")):
        codes = result.series[key]
        total = 0
        for code, name in REGION_NAMES.items():
            path = f"/signals/region/{source}/{name}"
            if path not in rec.static:
                assert not np.any(codes == code)
                continue
            style = rec.static[path]
            assert "SeriesLines:names" not in style
            assert style["SeriesPoints:names"] == [f"{source}: {name} ({code})"]
            values = rec.scalars.get(path, [])
            assert set(values) <= {float(code)}
            assert len(values) == np.count_nonzero(codes == code)
            total += len(values)
        assert total == len(codes)
        for name in ("A", "B", "C"):
            assert f"/signals/region/{source}/{name}" in rec.static  # the key is always shown


def test_the_phase_plane_has_axes_ticks_separatrix_and_true_signs(recorded):
    """Asserts the axes lie on ωp = 0 and φ = 0, the separatrix on ωp = −kφ, the markers have
    a radius in UI points, the plotted points are the true (φ, ωp), and the plot's transform
    flips the y axis."""
    result, _, rec, _ = recorded
    k = result.chair.k_rad_s
    strips = rec.component("LineStrips2D:strips")
    (axis_phi,) = strips["/phase_plane/plot/axis_phi"]
    assert all(y == 0.0 for _, y in axis_phi) and axis_phi[0][0] < 0.0 < axis_phi[-1][0]
    (axis_omega,) = strips["/phase_plane/plot/axis_omega"]
    assert all(x == 0.0 for x, _ in axis_omega)
    (sep,) = strips["/phase_plane/plot/separatrix"]
    np.testing.assert_allclose([w for _, w in sep], [-k * p for p, _ in sep])
    labels = rec.static["/phase_plane/plot/tick_labels"]["Points2D:labels"]
    assert "φ [rad]" in labels and "ωp [rad/s]" in labels and len(labels) > 4
    for name in ("truth", "estimate"):
        assert rec.static[f"/phase_plane/plot/{name}"]["Points2D:radii"][0] < -1.0
    (path,) = strips["/phase_plane/plot/truth_path"]
    s = result.series
    np.testing.assert_allclose(path, np.column_stack([s["phi_rad"], s["pitch_rate_rad_s"]]))
    (scale,) = rec.static["/phase_plane/plot"]["Transform3D:scale"]
    assert scale[0] > 0.0 > scale[1]
    assert rec.rows["/phase_plane/plot/truth"] == len(s["time_s"]) // 10


def test_the_3d_view_tracks_a_camera_that_follows_the_chair(recorded):
    """Asserts the blueprint's 3-D eye tracks the follow camera, a pinhole whose parent moves
    with the chair's frame at a fixed 2-6 m offset, and whose forward axis points at it."""
    result, _, rec, bp = recorded
    (target,) = bp.component("EyeControls3D:tracking_entity").values()
    assert target == [f"/{CAMERA}"]
    assert "Pinhole:image_from_camera" in rec.static[target[0]]
    parent = target[0].rsplit("/", 1)[0]
    frame = result.bodies[CHAIR_BODY][0]
    assert rec.rows[parent] == len(frame) > 0
    (follow,) = rec.latest[parent]["Transform3D:translation"]  # the last sample
    np.testing.assert_allclose(follow - frame[-1], CAMERA_OFFSET_M, atol=1e-5)
    assert 2.0 < np.linalg.norm(CAMERA_OFFSET_M) < 6.0
    (rotation,) = rec.static[target[0]]["Transform3D:mat3x3"]
    forward = np.reshape(rotation, (3, 3), order="F")[:, 2]  # rerun stores column-major
    np.testing.assert_allclose(forward, -np.asarray(CAMERA_OFFSET_M)
                               / np.linalg.norm(CAMERA_OFFSET_M), atol=1e-6)


def test_the_disturbance_panel_keeps_the_estimate_scale(recorded):
    """Asserts the d_f panel's y range holds the whole estimate, and the model-implied series
    has a panel of its own."""
    result, _, _, bp = recorded
    ranges = list(bp.component("ScalarAxis:range").values())
    est = result.series["ctrl_d_f"]
    assert any(lo <= est.min() and est.max() <= hi for (lo, hi), in ranges)
    queries = [q for c in bp.latest.values() for q in c.get("ViewContents:query", [])]
    assert "/signals/disturbance/model_implied" in queries


def test_robust_range_ignores_a_spike():
    """Asserts one +4800 N·m sample among ±10 N·m noise leaves the range within ±15 N·m."""
    y = np.sin(np.linspace(0.0, 20.0, 1000)) * 10.0
    y[500] = 4800.0
    lo, hi = robust_range(y)
    assert -15.0 < lo < -9.0 and 9.0 < hi < 15.0


def test_phase_frame_holds_the_data_and_the_origin_in_a_flipped_unit_square():
    """Asserts the fitted bounds hold the points and the origin, and the scale maps them to a
    unit square with ωp pointing up on screen (negative y scale)."""
    f = PhaseFrame.fit(np.array([[-0.3, 0.1], [-0.1, -0.2]]))
    assert f.phi[0] < -0.3 and f.phi[1] > 0.0 and f.omega[0] < -0.2 and f.omega[1] > 0.1
    sx, sy, _ = f.scale
    assert sx * (f.phi[1] - f.phi[0]) == pytest.approx(1.0)
    assert sy * (f.omega[1] - f.omega[0]) == pytest.approx(-1.0)


@pytest.mark.parametrize(("lo", "hi", "expected"), [(-0.33, 0.05, [-0.3, -0.2, -0.1]),
                                                     (-2.2, 1.1, [-2.0, -1.0, 1.0])])
def test_nice_ticks_are_round_and_leave_out_zero(lo, hi, expected):
    """Asserts the ticks are 1-2-5 steps within the range, without 0 (the origin)."""
    np.testing.assert_allclose(nice_ticks(lo, hi), expected)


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
