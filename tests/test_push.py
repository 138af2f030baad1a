"""Tests of wheelchair_env.push: stroke timing and impulse against the closed forms."""

from __future__ import annotations

import math
import pickle

import numpy as np
import pytest

from wheelchair_core.errors import ConfigError
from wheelchair_env.push import (
    SPEED_PERCEPTION_TIME_S,
    CallablePush,
    CruisingRider,
    NoPush,
    PushStrokes,
    StrokeArrays,
    make_push,
    stroke_torques,
)

H = 1e-4  # sampling step of the torque profiles, s
M: dict = {}  # scripted models ignore the readings


def profile(model: PushStrokes, t_end: float, h: float = H) -> tuple[np.ndarray, np.ndarray]:
    """Torque sampled at the midpoints of [0, t_end] with step h: (t, τ (n, 2)), the model's
    formula evaluated at once for the n times (its parameters broadcast)."""
    t = (np.arange(round(t_end / h)) + 0.5) * h
    return t, stroke_torques(StrokeArrays((model,)), t)


def onsets_and_offsets(t: np.ndarray, on: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Times at which a boolean signal switches on and off."""
    d = np.diff(on.astype(int))
    return t[1:][d == 1], t[1:][d == -1]


def stroke_impulse(model: PushStrokes, k: int, h: float = H) -> float:
    """Midpoint-rule integral of the left torque over stroke k, N·m·s (error O(h²), ≪ 1e-6)."""
    t0 = model.start_s + model.phase_s + k * model.period_s
    n = round(model.push_time_s / h)
    hh = model.push_time_s / n
    return sum(model(t0 + (i + 0.5) * hh, M)[0] for i in range(n)) * hh


def test_default_strokes_have_the_configured_period_duty_and_peak():
    """Asserts that onsets are 1/cadence apart, the hand is on the rim push_fraction of each
    cycle and the maximum is the peak (tolerances: one sampling step H)."""
    p = PushStrokes(cadence_hz=1.25, peak_torque_nm=20.0, push_fraction=0.35, start_s=0.3)
    t, tau = profile(p, 5.0)
    on, off = onsets_and_offsets(t, tau[:, 0] > 0)
    period = 1 / 1.25
    np.testing.assert_allclose(np.diff(on), period, atol=H)
    np.testing.assert_allclose(off - on[: off.size], 0.35 * period, atol=H)
    assert on[0] == pytest.approx(0.3, abs=H)
    assert tau.max() == pytest.approx(20.0, rel=1e-6)
    assert tau.min() == 0.0
    assert p.period_s == pytest.approx(period) and p.push_time_s == pytest.approx(0.35 * period)


@pytest.mark.parametrize(
    ("shape", "factor"),
    [("half-sine", 2 / math.pi), ("trapezoid", 1 - 0.25)],
)
def test_impulse_per_stroke_matches_the_closed_form(shape, factor):
    """Asserts ∫τ dt per stroke = peak·push_time·2/π (half-sine) or ·(1 − ramp) (trapezoid)."""
    p = PushStrokes(cadence_hz=0.9, peak_torque_nm=18.0, push_fraction=0.4, shape=shape,
                    phase_s=0.17)
    expected = 18.0 * p.push_time_s * factor
    for k in (0, 3):
        assert stroke_impulse(p, k) == pytest.approx(expected, rel=1e-6)


def test_torque_is_zero_before_start_plus_phase_and_after_stop():
    """Asserts that no torque is applied before the first stroke or at/after stop_s."""
    p = PushStrokes(start_s=1.0, phase_s=0.25, stop_s=2.4)
    t, tau = profile(p, 5.0)
    first = t[tau[:, 0] > 0][0]
    assert first == pytest.approx(1.25, abs=H)
    assert np.all(tau[t < 1.25] == 0.0)
    assert np.all(tau[t >= 2.4] == 0.0)
    assert np.all(tau[(t > 2.3) & (t < 2.4)] > 0.0)  # stroke 2.25-2.65 s is cut at stop_s


def test_n_strokes_limits_the_number_of_strokes():
    """Asserts that exactly n_strokes strokes happen."""
    t, tau = profile(PushStrokes(n_strokes=3), 10.0)
    on, _ = onsets_and_offsets(t, tau[:, 0] > 0)
    assert on.size == 3


def test_the_profile_at_once_equals_the_model_called_at_each_time():
    """Asserts that the batched formula over n times equals n calls of the model, bit for
    bit, for both shapes and a limited, stopped rider."""
    for p in (PushStrokes(n_strokes=2, stop_s=2.2), PushStrokes(shape="trapezoid")):
        t, tau = profile(p, 3.0, h=1e-3)
        np.testing.assert_array_equal(tau, np.array([p(ti, M) for ti in t]))


def test_left_and_right_scales_multiply_each_wheel():
    """Asserts τ_left = left_scale·τ and τ_right = right_scale·τ at every instant."""
    base = PushStrokes()
    steer = PushStrokes(left_scale=0.5, right_scale=2.0)
    for t in np.linspace(0.0, 4.0, 101):
        b, s = base(t, M), steer(t, M)
        assert s[0] == pytest.approx(0.5 * b[0]) and s[1] == pytest.approx(2.0 * b[1])


def test_single_push_is_one_half_sine_of_given_peak_start_and_duration():
    """Asserts that the single push lasts duration_s from start_s, peaks mid-way and has the
    half-sine impulse 2/π·peak·duration."""
    p = PushStrokes.single(peak_torque_nm=60.0, start_s=2.0, duration_s=0.3)
    t, tau = profile(p, 6.0)
    nonzero = t[tau[:, 0] > 0]
    assert nonzero[0] == pytest.approx(2.0, abs=H) and nonzero[-1] == pytest.approx(2.3, abs=H)
    assert p(2.15, M)[0] == pytest.approx(60.0)
    assert np.sum(tau[:, 0]) * H == pytest.approx(60.0 * 0.3 * 2 / math.pi, rel=1e-6)


def test_no_push_is_always_zero():
    """Asserts that NoPush returns (0, 0)."""
    np.testing.assert_array_equal(NoPush()(1.0, M), [0.0, 0.0])


def test_outputs_are_new_float_arrays_of_shape_two():
    """Asserts shape (2,), float64, and that callers may mutate the result."""
    p = PushStrokes()
    a = p(0.6, M)
    assert a.shape == (2,) and a.dtype == np.float64
    a[:] = -1.0
    assert np.all(p(0.6, M) > 0.0)


def gain_push(t, measured):
    """Module-level push function (picklable): proportional to the measured gyro y rate."""
    return 10.0 * np.array([measured["gyro"][1], measured["gyro"][1]])


def test_callable_push_passes_readings_and_pickles_with_a_module_function():
    """Asserts that CallablePush forwards t and readings, and round-trips through pickle."""
    c = CallablePush(gain_push)
    readings = {"gyro": np.array([0.0, 0.5, 0.0])}
    np.testing.assert_array_equal(c(0.0, readings), [5.0, 5.0])
    c2 = pickle.loads(pickle.dumps(c))
    np.testing.assert_array_equal(c2(0.0, readings), [5.0, 5.0])


@pytest.mark.parametrize(
    ("ret", "match"),
    [((1.0, 2.0, 3.0), "shape"), (5.0, "shape"), ((1.0, math.nan), "non-finite"),
     ((math.inf, 0.0), "non-finite"), (("a", "b"), "expected 2 numbers")],
)
def test_callable_push_rejects_bad_outputs_with_value_error(ret, match):
    """Asserts a clear ValueError for a wrong shape, non-finite or non-numeric output."""
    with pytest.raises(ValueError, match=match):
        CallablePush(lambda t, m: ret)(0.0, M)


def test_callable_push_forwards_reset_to_the_function():
    """Asserts that reset(rng) reaches fn.reset when fn has one."""

    class Rider:
        seen = None

        def reset(self, rng):
            self.seen = rng

        def __call__(self, t, measured):
            return (0.0, 0.0)

    rider, rng = Rider(), np.random.default_rng(0)
    CallablePush(rider).reset(rng)
    assert rider.seen is rng


def test_make_push_dispatches_names_models_and_callables():
    """Asserts the mapping of make_push's accepted specs to models."""
    assert make_push("none") == NoPush()
    assert make_push(None) == make_push("default") == make_push("strokes") == PushStrokes()
    p = PushStrokes(peak_torque_nm=30.0)
    assert make_push(p) is p
    assert isinstance(make_push(gain_push), CallablePush)


@pytest.mark.parametrize("spec", ["hard", 42])
def test_make_push_rejects_unknown_specs_listing_the_allowed_names(spec):
    """Asserts a ConfigError that lists the accepted names."""
    with pytest.raises(ConfigError, match="'none', 'default', 'strokes'"):
        make_push(spec)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [({"cadence_hz": 0.0}, "cadence_hz"), ({"peak_torque_nm": -1.0}, "peak_torque_nm"),
     ({"peak_torque_nm": 500.0}, "peak_torque_nm"), ({"push_fraction": 0.0}, "push_fraction"),
     ({"push_fraction": 1.5}, "push_fraction"), ({"left_scale": 4.0}, "left_scale"),
     ({"right_scale": -0.1}, "right_scale"), ({"start_s": -1.0}, "start_s"),
     ({"stop_s": 0.2}, "stop_s"), ({"phase_s": math.nan}, "phase_s"),
     ({"shape": "square"}, "shape"), ({"ramp_fraction": 0.6}, "ramp_fraction"),
     ({"n_strokes": 0}, "n_strokes"), ({"n_strokes": 2.0}, "n_strokes")],
)
def test_bad_push_config_raises_config_error_naming_the_field(kwargs, field):
    """Asserts that each invalid field raises a ConfigError whose message names it."""
    with pytest.raises(ConfigError, match=field):
        PushStrokes(**kwargs)


def test_single_push_rejects_a_non_positive_duration():
    """Asserts that a zero-length single push is refused."""
    with pytest.raises(ConfigError, match="duration_s"):
        PushStrokes.single(50.0, 1.0, 0.0)


def test_push_strokes_pickle_round_trip_keeps_behaviour():
    """Asserts that a pickled PushStrokes equals the original and gives the same torques."""
    p = PushStrokes(cadence_hz=1.1, phase_s=0.2, shape="trapezoid")
    q = pickle.loads(pickle.dumps(p))
    assert q == p
    for t in (0.5, 0.8, 1.33, 2.0):
        np.testing.assert_array_equal(q(t, M), p(t, M))


def _ride(rider: CruisingRider, speed_m_s: float, t_end: float, dt: float = 1e-3):
    """Feed ``rider`` the encoder readings of a chair rolling at a constant speed; returns the
    sample times and torques (n, 2)."""
    rider.reset(None)
    t = np.arange(round(t_end / dt)) * dt
    tau = []
    for ti in t:
        angle = speed_m_s / rider.wheel_radius_m * ti
        tau.append(rider.torques(float(ti), {"encoder": np.array([angle, angle])}))
    return t, np.array(tau)


def test_cruising_rider_perceives_speed_through_a_first_order_lag():
    """Asserts that at a constant true speed v the perceived speed after time t is
    v·(1 − (1 − Δt/T)^(n−1)), the discrete first-order lag of the docstring (the first
    reading only sets the reference), to round-off."""
    rider = CruisingRider(target_speed_m_s=1.0)
    dt, n, v = 1e-3, 400, 0.8
    _ride(rider, v, n * dt, dt)
    expected = v * (1.0 - (1.0 - dt / SPEED_PERCEPTION_TIME_S) ** (n - 1))
    assert rider.perceived_speed_m_s == pytest.approx(expected, rel=1e-9)


def test_cruising_rider_takes_strokes_below_the_target_and_skips_them_above():
    """Asserts that a rider going slower than its target pushes exactly like the strokes it
    wraps, and one going faster (perceived so before the first stroke) never pushes."""
    kw = {"target_speed_m_s": 1.0, "start_s": 2.0, "peak_torque_nm": 20.0}
    strokes = PushStrokes(start_s=2.0, peak_torque_nm=20.0)
    t, slow = _ride(CruisingRider(**kw), 0.5, 5.0)
    assert np.array_equal(slow, np.array([strokes.torques(float(ti), M) for ti in t]))
    assert slow.max() == pytest.approx(20.0, rel=1e-3)  # the strokes did happen
    _, fast = _ride(CruisingRider(**kw), 1.5, 5.0)
    assert not fast.any()


def test_cruising_rider_decides_once_per_stroke():
    """Asserts that the decision is taken at the stroke's start: a rider who crosses its
    target mid-stroke finishes that stroke (no torque cut), then skips the next ones."""
    rider = CruisingRider(target_speed_m_s=1.0, start_s=0.5)
    rider.reset(None)
    dt, r = 1e-3, rider.wheel_radius_m
    angle, tau = 0.0, []
    for i in range(2500):  # slow until 0.7 s (mid first stroke), then fast
        t = i * dt
        tau.append(rider.torques(t, {"encoder": np.array([angle, angle])})[0])
        angle += (0.3 if t < 0.7 else 2.5) / r * dt
    tau = np.array(tau)
    first = tau[501:900]  # stroke 0: (0.5, 0.9) s, push_time 0.4 s; sin(0) = 0 at its start
    assert (first > 0).all()
    assert not tau[1500:2500].any()  # strokes 1 and 2 skipped


def test_cruising_rider_ignores_missing_readings_and_pickles():
    """Asserts that NaN encoder readings leave the perceived speed unchanged and that a
    pickled rider behaves the same."""
    rider = CruisingRider()
    rider.reset(None)
    rider.torques(0.0, {"encoder": np.array([0.0, 0.0])})
    rider.torques(0.01, {"encoder": np.array([0.05, 0.05])})
    before = rider.perceived_speed_m_s
    rider.torques(0.02, {"encoder": np.array([np.nan, 0.1])})
    assert rider.perceived_speed_m_s == before
    copy = pickle.loads(pickle.dumps(rider))
    obs = {"encoder": np.array([0.2, 0.2])}
    assert copy.torques(0.6, obs) == rider.torques(0.6, obs)
    assert np.array_equal(rider(0.7, obs), np.array(copy.torques(0.7, obs)))


@pytest.mark.parametrize("kwargs, field", [
    ({"target_speed_m_s": 0.0}, "target_speed_m_s"),
    ({"target_speed_m_s": 4.0}, "target_speed_m_s"),
    ({"wheel_radius_m": 0.05}, "wheel_radius_m"),
    ({"cadence_hz": -1.0}, "cadence_hz"),
])
def test_bad_cruising_rider_config_raises_config_error_naming_the_field(kwargs, field):
    """Asserts that out-of-range cruising-rider settings are refused, naming the field."""
    with pytest.raises(ConfigError, match=field):
        CruisingRider(**kwargs)
