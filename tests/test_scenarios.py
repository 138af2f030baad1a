"""Tests of scenarios: TOML data and validation, every built-in, metrics' physical meaning."""

from __future__ import annotations

import math

import numpy as np
import pytest

from scenarios.library import builtin_names, load
from scenarios.metrics import METRIC_NAMES, compute_metrics
from scenarios.params import PARAMS, apply_params
from scenarios.runner import run_scenario, run_scenarios
from scenarios.scenario import load_scenario_file, scenario_from_dict
from wheelchair_core.errors import ConfigError

SHORT_S = "0.3"
"""Horizon of the smoke runs, s: long enough for the observer and the push to start (0.3 s =
300 control steps), short enough that all built-ins run in a few seconds."""

ID_KEYS = ("scenario", "controller", "params", "seed")


def test_the_seven_scenarios_of_the_issue_are_built_in():
    """Asserts that every scenario the paper implies (SPEC §7) is a built-in."""
    expected = {"tip-over", "hill-climb", "hold-on-hill", "descent", "cross-slope", "observer",
                "course"}
    assert expected <= set(builtin_names())


@pytest.mark.parametrize("name", builtin_names())
def test_every_builtin_runs_on_a_short_horizon_and_reports_every_metric(name):
    """Asserts that each built-in runs and reports every metric key plus the run's identity."""
    s, values = apply_params(load(name), [("duration_s", SHORT_S)])
    m = run_scenario(s, values).metrics
    assert set(m) == set(METRIC_NAMES) | set(ID_KEYS)
    assert m["scenario"] == name and m["params"] == {"duration_s": 0.3}
    assert m["simulated_s"] == pytest.approx(0.3, abs=1e-9)
    assert not m["tipped"] and m["physics_error"] is None


def test_an_unknown_key_is_rejected_naming_it_and_the_allowed_keys():
    """Asserts that a typo in a scenario table raises ConfigError naming key and allowed keys."""
    with pytest.raises(ConfigError, match=r"rider\.mass_kgg.*allowed: keys .*mass_kg"):
        scenario_from_dict({"name": "x", "rider": {"mass_kgg": 70}})
    with pytest.raises(ConfigError, match=r"^durration_s .*allowed: keys .*duration_s"):
        scenario_from_dict({"name": "x", "durration_s": 3})
    with pytest.raises(ConfigError, match=r"push\[0\]\.peak"):
        scenario_from_dict({"name": "x", "push": [{"type": "strokes", "peak": 3}]}).validate()


def test_a_user_scenario_file_loads_without_code_changes(tmp_path):
    """Asserts that a TOML file written by a user is a runnable scenario."""
    p = tmp_path / "mine.toml"
    p.write_text('name = "mine"\nduration_s = 0.2\n[terrain]\npreset = "ramp"\nangle_deg = 3.0\n'
                 '[[push]]\ntype = "none"\n[controller]\nname = "conventional"\n'
                 '[controller.params]\nalpha = 2.0\n', encoding="utf-8")
    s = load(str(p))
    assert s.terrain_params == {"angle_deg": 3.0} and s.controller_params == {"alpha": 2.0}
    assert run_scenario(s).metrics["simulated_s"] == pytest.approx(0.2)
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "bad"\n[controller]\nname = "paper"\n[controller.params]\n'
                   'betta = 3\n', encoding="utf-8")
    with pytest.raises(ConfigError, match="betta"):
        load_scenario_file(bad)


@pytest.mark.parametrize("line, message", [
    ('duration_s = "abc"', r"^duration_s = 'abc' .*a number from 0.0 to 60.0 s"),
    ("duration_s = [1]", r"^duration_s = \[1\] .*a number"),
    ("duration_s = true", r"^duration_s = True .*a number"),
    ('climb_distance_m = "3"', r"^climb_distance_m = '3' .*a number from 0.0 to 100.0 m"),
    ('metrics = "distance_m"', r"^metrics = 'distance_m' .*a list of metric names"),
    ('metrics = ["distance_m", "speed"]', r"^metrics\[1\] = 'speed' .*'rollback_m'"),
    ("description = 3", r"^description = 3 .*a string"),
])
def test_a_scenario_file_with_a_wrong_type_is_refused_before_anything_runs(tmp_path, line,
                                                                           message):
    """Asserts that a string, list or bool where a number (or a list where a string) belongs
    raises ConfigError naming the field when the file is loaded, not after the run (a string
    climb_distance_m once passed the range check and crashed the metrics)."""
    p = tmp_path / "typed.toml"
    p.write_text(f'name = "typed"\n{line}\n', encoding="utf-8")
    with pytest.raises(ConfigError, match=message):
        load(str(p))


def test_numbers_in_a_scenario_file_are_floats_whatever_toml_type_they_have(tmp_path):
    """Asserts that integer TOML numbers (duration_s = 2) are accepted and stored as floats."""
    p = tmp_path / "ints.toml"
    p.write_text('name = "ints"\nduration_s = 2\nclimb_distance_m = 3\n', encoding="utf-8")
    s = load(str(p))
    assert (s.duration_s, s.climb_distance_m) == (2.0, 3.0)
    assert type(s.duration_s) is float and type(s.climb_distance_m) is float


def test_set_values_out_of_range_or_for_the_wrong_controller_are_rejected():
    """Asserts that --set checks ranges, names and whether the parameter applies."""
    s = load("tip-over")
    with pytest.raises(ConfigError, match=r"beta = 500.0 .*\[0.0, 100.0\]"):
        apply_params(s, [("beta", "500")])
    with pytest.raises(ConfigError, match="only with controller 'paper'"):
        apply_params(s, [("controller", "conventional"), ("bd", "10")])
    with pytest.raises(ConfigError, match="only on terrains"):
        apply_params(s, [("slope_deg", "3")])
    s2, values = apply_params(s, [("alpha_max", "2"), ("controller", "conventional")])
    assert s2.controller_params == {"alpha": 2.0} and values["controller"] == "conventional"


def test_choosing_a_controller_keeps_the_scenario_params_it_accepts():
    """Asserts that --controller keeps [controller.params] when it names the same controller,
    keeps the ones the new controller accepts when it switches, and drops the others."""
    s = load("tip-over").replace(controller_params={"beta": 3.0, "rise_time_constant_s": 0.2})
    same, _ = apply_params(s, [("controller", "paper")])
    assert same.controller_params == {"beta": 3.0, "rise_time_constant_s": 0.2}
    conv, _ = apply_params(s, [("controller", "conventional")])
    assert conv.controller_params == {"rise_time_constant_s": 0.2}  # beta: paper only
    none, _ = apply_params(s, [("controller", "none")])
    assert none.controller_params == {}


@pytest.mark.parametrize("assignments, message", [
    ([("controller", "conventional"), ("bd", "0")], r"^bd = 0.0 .*only with controller 'paper'"),
    ([("controller", "none"), ("derivative_filter", "0.01")], r"^derivative_filter = 0.01 "),
    ([("controller", "none"), ("lateral_damping", "4")], r"^lateral_damping = 4.0 "),
    ([("push_peak_nm", "20")], r"^push_peak_nm = 20.0 .*only in scenarios with a push"),
    ([("push_start_s", "1")], r"^push_start_s = 1.0 "),
    ([("seed", "1.5")], r"^seed = '1.5' .*an integer from 0"),
])
def test_set_errors_name_the_set_name_the_user_typed(assignments, message):
    """Asserts that a refused --set names the parameter as typed (bd, not damping_nms) and
    says an integer where one is needed."""
    with pytest.raises(ConfigError, match=message):
        apply_params(load("hold-on-hill"), assignments)


#: A valid value for every documented --set name (a name added without one fails the test).
_SET_VALUES = {
    "beta": "3", "alpha_max": "2", "bd": "30", "jd": "4", "kd": "20", "derivative_filter": "0.01",
    "gravity": "off", "lateral": "on", "lateral_stiffness": "500", "lateral_damping": "40",
    "law": "constant", "encoder_form": "paper", "rise_time_constant_s": "0.1",
    "fall_time_constant_s": "0.5", "slope_deg": "4", "cross_slope_deg": "3",
    "step_height_m": "-0.03", "friction": "0.8", "rider_mass_kg": "90",
    "peak_motor_torque_nm": "30", "anti_tip": "on", "push_peak_nm": "25", "push_start_s": "0.01",
    "sensors": "ideal", "controller": "paper", "duration_s": "0.05", "seed": "3",
}


@pytest.mark.parametrize("name", [p.name for p in PARAMS])
def test_every_set_name_reaches_a_run(name):
    """Asserts that each documented --set name, with a valid value, changes the scenario and
    the run is built and stepped with it (a name mapped to a field nothing accepts fails here:
    ``lateral_gain`` once did, after the lateral compensator lost its gain)."""
    assert set(_SET_VALUES) == {p.name for p in PARAMS}
    base = apply_params(load("course"), [("duration_s", "0.05")])[0]
    s, values = apply_params(base, [(name, _SET_VALUES[name])])
    assert s != base or name in ("controller", "duration_s")  # the value landed somewhere
    assert run_scenario(s, values).metrics["simulated_s"] == pytest.approx(0.05)


def test_more_bd_means_less_rollback_on_hold_on_hill():
    """Asserts that a larger Bd rolls the unpushed chair back less (eq. 11: creep d/(B+Bd))."""
    made = [apply_params(load("hold-on-hill"), [("duration_s", "3"), ("bd", bd)])
            for bd in ("5", "80")]
    rollback = []
    for r in run_scenarios([s for s, _ in made], [v for _, v in made]):
        assert r.metrics["rider_work_j"] == 0.0  # no push at all
        rollback.append(r.metrics["rollback_m"])
    # Creep speed ∝ 1/(B + Bd): 16× more damping must at least halve the roll-back.
    assert rollback[1] < 0.5 * rollback[0]


def test_beta_3_does_not_tip_where_constant_alpha_tips():
    """Asserts the paper's claim on tip-over: constant α = 3 tips, the α law with β = 3 does not
    (Fig. 11), and the margin to the separatrix says so too."""
    base = load("tip-over")
    conv, law = (r.metrics for r in run_scenarios(
        [apply_params(base, [("controller", "conventional"), ("duration_s", "2.5")])[0],
         apply_params(base, [("beta", "3"), ("duration_s", "2.5")])[0]]))
    assert conv["tipped"] and conv["min_separatrix_margin_rad_s"] < 0.0
    assert conv["time_in_region_c_s"] > 0.0
    assert not law["tipped"] and law["min_separatrix_margin_rad_s"] > 0.0
    assert law["time_in_region_c_s"] == 0.0
    assert law["max_pitch_rad"] < conv["max_pitch_rad"]


def _series(dist, n=None):
    n = len(dist) if n is None else n
    z = np.zeros(n)
    z2 = np.zeros((n, 2))
    return {"time_s": np.arange(1, n + 1) * 0.1, "tipped": np.zeros(n, bool),
            "distance_m": np.asarray(dist, float), "phi_rad": np.full(n, -0.3),
            "pitch_rate_rad_s": z, "wheel_speed_rad_s": z2, "motor_torque_nm": z2,
            "push_torque_nm": z2, "heading_rad": np.linspace(0.0, 0.2, n), "pitch_rad": z,
            "region": np.zeros(n, np.int8), "rider_power_w": np.ones(n),
            "lateral_deviation_m": np.linspace(0.0, -1.0, n), "forward_speed_m_s": z,
            "ctrl_alpha": np.full(n, math.nan), "ctrl_theta_p": np.full(n, math.nan),
            "ctrl_omega_f": np.full(n, math.nan)}


def test_metrics_follow_their_definitions_on_a_scripted_trajectory():
    """Asserts roll-back, climb time, drift, work and n/a metrics on a hand-made trajectory."""
    s = _series([0.0, 1.0, 2.0, 1.5, 0.5, 1.0, 3.2, 3.0])
    m = compute_metrics(s, 0.1, 5.0, climb_distance_m=3.0, controller="none")
    assert m["rollback_m"] == pytest.approx(1.5)  # from 2.0 back to 0.5
    assert m["climb_time_s"] == pytest.approx(0.7)  # 7th sample at t = 0.7 s
    assert m["distance_m"] == pytest.approx(3.0)
    assert m["heading_drift_rad"] == pytest.approx(0.2)
    assert m["lateral_deviation_m"] == pytest.approx(-1.0)
    assert m["rider_work_j"] == pytest.approx(0.8)  # 1 W for 8 × 0.1 s
    assert m["min_separatrix_margin_rad_s"] == pytest.approx(1.5)  # −kφ − ω = 5·0.3
    assert m["observer_pitch_rmse_rad"] is None and m["max_alpha"] is None
    assert m["tipped"] is False and m["tip_time_s"] is None
    assert m["steady_motor_torque_nm"] == 0.0


def test_distance_and_climb_time_count_from_the_start_pose_not_path_coordinate_0():
    """Asserts that with a reset at path coordinate 0.5 m (and sideways 0.2 m, heading 0.1
    rad) distance, climb time, roll-back, drift and deviation are measured from there."""
    s = _series([0.5, 1.5, 2.5, 2.0, 1.0, 1.5, 3.7, 3.5])
    start = {"distance_m": 0.5, "lateral_deviation_m": 0.2, "heading_rad": 0.1}
    m = compute_metrics(s, 0.1, 5.0, climb_distance_m=3.0, controller="none", start=start)
    assert m["distance_m"] == pytest.approx(3.0)  # 3.5 − 0.5
    assert m["climb_time_s"] == pytest.approx(0.7)  # 3.7 − 0.5 ≥ 3 first at the 7th sample
    assert m["rollback_m"] == pytest.approx(1.5)
    assert m["heading_drift_rad"] == pytest.approx(0.1)  # 0.2 − 0.1
    assert m["lateral_deviation_m"] == pytest.approx(-1.2)  # −1.0 − 0.2
    back = compute_metrics(_series([-0.1, -0.2, -0.3]), 0.1, 5.0, controller="none",
                           start={**start, "distance_m": 0.0})
    assert back["rollback_m"] == pytest.approx(0.3)  # the start counts as reached


def test_rollback_equals_minus_distance_when_the_chair_only_rolls_back_on_a_ramp():
    """Asserts that on hold-on-hill with Bd = 0 (the chair creeps back from the start: the env
    settles it at path coordinate ≈ −0.025 m) roll-back = −distance, both from the start
    pose, not from path coordinate 0 or from the first step."""
    s, v = apply_params(load("hold-on-hill"), [("duration_s", "0.5"), ("bd", "0")])
    r = run_scenario(s, v)
    d = r.series["distance_m"]
    assert d[0] < -0.01 and d[-1] < d[0] - 0.03  # not at coordinate 0; creeps back
    m = r.metrics
    assert m["distance_m"] < -0.03
    # The chair may nudge forward by micrometres while the loop engages (measured ≤ 3e-6 m),
    # which adds that nudge to the roll-back; the offset this guards against is 0.025 m.
    assert m["rollback_m"] == pytest.approx(-m["distance_m"], abs=1e-4)


@pytest.mark.parametrize("jobs", [0, -1, 1.5, True])
def test_run_variants_refuses_a_job_count_below_one(jobs):
    """Asserts that report/demo's runner refuses jobs < 1 or a non-integer before any run."""
    from scenarios.batch import run_variants

    with pytest.raises(ConfigError, match=r"^jobs = .*an integer ≥ 1"):
        run_variants([(load("tip-over"), (("duration_s", "0.05"),))], jobs=jobs)


def test_lateral_compensation_reduces_heading_drift_on_the_cross_slope():
    """Asserts that the lateral compensator (SPEC §6) turns the chair downhill less."""
    made = [apply_params(load("cross-slope"), [("duration_s", "6"), ("lateral", lateral)])
            for lateral in ("on", "off")]
    results = run_scenarios([s for s, _ in made], [v for _, v in made])
    drift = {lateral: abs(r.metrics["heading_drift_rad"])
             for lateral, r in zip(("on", "off"), results, strict=True)}
    # Measured on the 5° built-in, 6 s (≈ 7.3 m): 0.014 rad with vs 0.125 rad without (10 s:
    # 0.014 vs 0.31). The claim is at least halving; 0.1 keeps the turn well above noise.
    assert drift["off"] > 0.1  # the downhill turn is real
    assert drift["on"] < 0.5 * drift["off"]


def test_every_run_of_a_batch_equals_the_run_alone_to_the_bit():
    """Asserts that runs stepped together (two sharing a controller spec, one that tips and
    drops out early, other scenarios, controllers and lengths) give, series, metrics and body
    poses, exactly what each gives alone; and that body sampling leaves the numbers alone."""
    tip = load("tip-over")
    made = [apply_params(tip, [("controller", "conventional"), ("duration_s", "1.0")]),
            apply_params(load("hill-climb"), [("duration_s", "0.2")]),
            apply_params(tip, [("controller", "conventional"), ("duration_s", "0.3"),
                               ("seed", "4")]),
            apply_params(load("cross-slope"), [("duration_s", "0.25"), ("controller", "none")])]
    together = run_scenarios([s for s, _ in made], [v for _, v in made], body_every=7)
    assert together[0].metrics["tipped"] and together[0].metrics["simulated_s"] < 1.0
    plain = run_scenarios([s for s, _ in made], [v for _, v in made])
    for (s, v), r, p in zip(made, together, plain, strict=True):
        alone = run_scenario(s, v, body_every=7)
        assert r.metrics == alone.metrics == p.metrics and r.start == alone.start
        assert r.series.keys() == alone.series.keys()
        for k, x in r.series.items():
            assert x.dtype == alone.series[k].dtype, k
            assert np.array_equal(x, alone.series[k], equal_nan=True), k
            assert np.array_equal(x, p.series[k], equal_nan=True), k
        assert np.array_equal(r.body_time_s, alone.body_time_s)
        for name, (pos, quat) in r.bodies.items():
            assert np.array_equal(pos, alone.bodies[name][0]), name
            assert np.array_equal(quat, alone.bodies[name][1]), name


def test_controller_estimates_are_stored_with_the_truth_of_the_same_instant():
    """Asserts that in a run's series the observer's pitch-rate estimate lines up with the
    truth of its own row, not the row before: with ideal sensors the same-row RMS error is
    several times smaller than against the truth one control step earlier (the estimate was
    stored one step after the truth it sat next to: 3.4e-3 against 4.5e-4 rad/s)."""
    s, v = apply_params(load("tip-over"), [("duration_s", "2"), ("sensors", "ideal")])
    series = run_scenario(s, v).series
    est, truth = series["ctrl_omega_p"], series["pitch_rate_rad_s"]
    same = float(np.sqrt(np.mean((est[1:] - truth[1:]) ** 2)))
    shifted = float(np.sqrt(np.mean((est[1:] - truth[:-1]) ** 2)))
    assert same < 0.5 * shifted


def test_a_run_that_ends_on_a_physics_error_keeps_the_last_valid_state():
    """Asserts that when a step ends on a MuJoCo warning the series and metrics end at the
    step before it (its row was MuJoCo's reset pose: distance back to the start), the streamed
    episode metrics leave the failed step out too, and the warning is reported."""
    s, v = apply_params(load("hold-on-hill"), [("duration_s", "1.0")])

    def break_after_300(batch, i, stepped):  # the 301st step starts from a NaN velocity
        if i == 299:
            batch.datas[0].qvel[0] = np.nan

    r = run_scenario(s, v, body_every=10, on_step=break_after_300)
    m = r.metrics
    assert m["physics_error"] and len(r.series["time_s"]) == 300
    assert m["simulated_s"] == pytest.approx(0.3)
    # the episode metrics the runner streamed are those of the series it kept
    kept = compute_metrics(r.series, r.dt, r.chair.k_rad_s, s.climb_distance_m,
                           m["physics_error"], s.controller, r.start)
    assert kept == {k: m[k] for k in METRIC_NAMES}
    short = run_scenario(*apply_params(load("hold-on-hill"), [("duration_s", "0.3")]))
    for k in ("distance_m", "final_speed_m_s", "max_pitch_rad", "rider_work_j"):
        assert m[k] == short.metrics[k], k  # the same 300 valid steps
    assert r.body_time_s[-1] <= 0.3
