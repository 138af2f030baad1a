"""Tests of the 2-DOF gravity compensator (SPEC §5) on the discretised linear plant."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.polynomial import polynomial as pnm
from scipy import signal

from controllers.gravity import (
    GravityCompensator,
    GravityParams,
    attenuation_filter,
    disturbance_response,
)
from controllers.linear_model import OMEGA_F, THETA_F
from controllers.measurements import read_measurements
from controllers.observer import KalmanObserver
from controllers.synthetic import LinearPlant, synthetic_chair
from wheelchair_core.errors import ConfigError

DT = 1e-3
CHAIR = synthetic_chair()
J, B = CHAIR.wheel_axis_inertia_kgm2, CHAIR.wheel_axis_damping_nms


def _closed_loop(params: GravityParams | None, seconds: float, d_of_t, r_of_t=lambda t: 0.0,
                 plant_inertia: float | None = None):
    """Plant + observer + compensator; returns t, ωf, θf, compensation torque."""
    chair = CHAIR
    plant_chair = CHAIR if plant_inertia is None else synthetic_chair(
        wheel_inertia_kgm2=CHAIR.wheel_inertia_kgm2 + plant_inertia - J)
    plant = LinearPlant(plant_chair, DT)
    obs = KalmanObserver()
    obs.reset(chair, DT)
    comp = GravityCompensator(params) if params is not None else None
    if comp is not None:
        comp.reset(chair, DT)
    n = round(seconds / DT)
    w, th, uu = np.zeros(n), np.zeros(n), np.zeros(n)
    u_motor = 0.0
    for k in range(n):
        t = k * DT
        obs.step(read_measurements(plant.observe()), plant.last_u, 0.0)
        if comp is None:
            u_motor = 0.0
        else:
            ul, ur = comp.torque(obs, np.array([plant.push]), np.zeros((1, 2)))[0]
            u_motor = ul + ur
        r = r_of_t(t)
        plant.step(np.array([u_motor / 2, u_motor / 2]), (r / 2, r / 2), d_of_t(t))
        w[k], th[k], uu[k] = plant.x[OMEGA_F], plant.x[THETA_F], u_motor
    return (np.arange(n) + 1) * DT, w, th, uu


def test_filter_realises_eq_11():
    """Asserts that P(1 − F) = 1/((J+Jd)s + B+Bd) as polynomials (F = C Pn/(1 + C Pn))."""
    p = GravityParams(damping_nms=30.0, inertia_kgm2=4.0)
    num, den = attenuation_filter(J, B, p)
    # P(1 − F) = (den − num) / ((J s + B) den)
    lhs_num = pnm.polysub(den[::-1], num[::-1])
    lhs_den = pnm.polymul([B, J], den[::-1])
    tn, td = disturbance_response(J, B, p)
    np.testing.assert_allclose(pnm.polymul(lhs_num, td[::-1]), pnm.polymul(tn[::-1], lhs_den),
                               rtol=1e-12, atol=1e-9)


@pytest.mark.parametrize("realisation", ["direct", "disturbance"])
@pytest.mark.parametrize("bd,jd", [(40.0, 5.0), (20.0, 0.0), (60.0, 10.0)])
def test_disturbance_step_response_equals_the_target_transfer_function(bd, jd, realisation):
    """Asserts ωf after a −20 N·m disturbance step follows 1/((J+Jd)s + B+Bd) within 2 %.

    2 % of the final value: the observer's disturbance estimate lags by ≈ 10-20 ms against a
    closed-loop time constant (J+Jd)/(B+Bd) of 0.2-0.5 s.
    """
    p = GravityParams(damping_nms=bd, inertia_kgm2=jd, realisation=realisation)
    if realisation == "direct" and jd >= 0.8 * J:
        with pytest.raises(ConfigError, match="inertia_kgm2"):
            GravityCompensator(p).reset(CHAIR, DT)
        return
    t, w, _, _ = _closed_loop(p, 3.0, lambda t: -20.0)
    _, y = signal.step(signal.lti(*disturbance_response(J, B, p)), T=t)
    ref = -20.0 * y
    assert np.max(np.abs(w - ref)) < 0.02 * abs(ref[-1])
    # the creep speed: d/(B+Bd)
    assert w[-1] == pytest.approx(-20.0 / (B + bd), rel=0.01)


@pytest.mark.parametrize("realisation", ["direct", "disturbance"])
@pytest.mark.parametrize("freq_hz", [0.2, 1.0, 3.0])
def test_disturbance_frequency_response_equals_the_target(freq_hz, realisation):
    """Asserts gain and phase of d → ωf at 0.2, 1, 3 Hz match the target within 3 % / 3°.

    Tolerance: the observer's bandwidth (≈ 16 Hz) adds ≲ 2° of lag at 3 Hz.
    """
    p = GravityParams(realisation=realisation)
    w0 = 2 * np.pi * freq_hz
    periods = 3
    seconds = max(2.0, periods / freq_hz) + 2.0
    t, w, _, _ = _closed_loop(p, seconds, lambda t: 10.0 * np.sin(w0 * t))
    sel = t >= t[-1] - periods / freq_hz
    tt, ww = t[sel], w[sel]
    # the plant state at t_k responds to d held over [t_{k-1}, t_k]: use the mid-interval phase
    basis = np.column_stack([np.sin(w0 * (tt - DT / 2)), np.cos(w0 * (tt - DT / 2))])
    coef, *_ = np.linalg.lstsq(basis, ww - ww.mean(), rcond=None)
    meas = complex(coef[0], coef[1]) / 10.0
    _, h = signal.freqs(*disturbance_response(J, B, p), worN=[w0])
    assert abs(meas) == pytest.approx(abs(h[0]), rel=0.03)
    assert np.degrees(abs(np.angle(meas / h[0]))) < 3.0


@pytest.mark.parametrize("tau", [0.005, 0.02])
def test_filtered_derivative_gives_its_own_transfer_function(tau):
    """Asserts that with Jd·s/(τs + 1) the step response follows 1/(Js + B + Bd + Jd s/(τs+1))
    within 2 % (as above), creeps at d/(B+Bd) (1 %: DC is untouched), and at 3 Hz matches that
    transfer function's gain and phase (3 %, 3°) while eq. 11's phase is further off.

    At τ = 0.02 s the two targets are 7° apart at 3 Hz, so the phase check tells them apart.
    """
    p = GravityParams(derivative_filter_s=tau)
    t, w, _, _ = _closed_loop(p, 3.0, lambda t: -20.0)
    _, y = signal.step(signal.lti(*disturbance_response(J, B, p)), T=t)
    assert np.max(np.abs(w + 20.0 * y)) < 0.02 * 20.0 * abs(y[-1])
    assert w[-1] == pytest.approx(-20.0 / (B + p.damping_nms), rel=0.01)
    w0 = 2 * np.pi * 3.0
    t, w, _, _ = _closed_loop(p, 3.0, lambda t: 10.0 * np.sin(w0 * t))
    sel = t >= t[-1] - 1.0
    basis = np.column_stack([np.sin(w0 * (t[sel] - DT / 2)), np.cos(w0 * (t[sel] - DT / 2))])
    coef, *_ = np.linalg.lstsq(basis, w[sel] - w[sel].mean(), rcond=None)
    meas = complex(coef[0], coef[1]) / 10.0
    _, h = signal.freqs(*disturbance_response(J, B, p), worN=[w0])
    _, h11 = signal.freqs(*disturbance_response(J, B, GravityParams()), worN=[w0])
    assert abs(meas) == pytest.approx(abs(h[0]), rel=0.03)
    assert np.degrees(abs(np.angle(meas / h[0]))) < 3.0
    if tau >= 0.02:
        assert np.degrees(abs(np.angle(meas / h11[0]))) > 4.0


def test_derivative_filter_is_refused_for_the_disturbance_form():
    """Asserts τ > 0 with realisation 'disturbance' is an error naming the field."""
    with pytest.raises(ConfigError, match="derivative_filter_s"):
        GravityParams(derivative_filter_s=0.01, realisation="disturbance")
    with pytest.raises(ConfigError, match="derivative_filter_s"):
        GravityParams(derivative_filter_s=-0.01)


@pytest.mark.parametrize("realisation", ["direct", "disturbance"])
def test_reference_response_is_unchanged_when_the_nominal_model_equals_the_plant(realisation):
    """Asserts that with Pn = P and no disturbance a push gives the same ωf with and without."""
    push = lambda t: 20.0 if 0.2 <= t < 0.7 else 0.0  # noqa: E731
    _, w0, _, _ = _closed_loop(None, 2.0, lambda t: 0.0, push)
    _, w1, _, u = _closed_loop(GravityParams(realisation=realisation), 2.0, lambda t: 0.0, push)
    np.testing.assert_allclose(w1, w0, rtol=0, atol=1e-9 * np.abs(w0).max())
    assert np.max(np.abs(u)) < 1e-6


def test_reference_response_changes_when_the_nominal_model_is_wrong():
    """Asserts the 2-DOF property needs Pn = P: a 30 % heavier plant makes the compensator act."""
    push = lambda t: 20.0 if 0.2 <= t < 0.7 else 0.0  # noqa: E731
    _, _, _, u = _closed_loop(GravityParams(), 2.0, lambda t: 0.0, push, plant_inertia=1.3 * J)
    assert np.max(np.abs(u)) > 1.0


def test_steady_compensation_torque_grows_with_bd_and_brakes_the_same_going_down():
    """Asserts the steady motor torque is −Bd/(B+Bd)·d, the same size uphill and downhill."""
    torques = []
    for bd in (20.0, 40.0):
        for d in (-20.0, 20.0):
            _, _, _, u = _closed_loop(GravityParams(damping_nms=bd), 4.0, lambda t, d=d: d)
            assert u[-1] == pytest.approx(-bd / (B + bd) * d, rel=0.01)
            torques.append(u[-1])
    assert abs(torques[2]) > abs(torques[0])
    assert torques[0] == pytest.approx(-torques[1], rel=1e-6)


def test_stiffness_term_holds_the_chair_on_the_hill():
    """Asserts that with Kd > 0 the chair stops (< 1 % of the creep speed) at θ ≈ d/Kd (5 %).

    Tolerances: the realisation feeds back d̂f only, so the estimate's lag leaves a small residue
    (≈ 1e-3 rad/s) in the plant's own slow mode J/B ≈ 19 s, which no term of C acts on.
    """
    p = GravityParams(stiffness_nm_rad=50.0, realisation="disturbance")
    _, w, th, _ = _closed_loop(p, 8.0, lambda t: -20.0)
    assert abs(w[-1]) < 0.01 * 20.0 / (B + p.damping_nms)
    assert abs(w[1000]) > 0.2 * 20.0 / (B + p.damping_nms)  # it did move first
    assert th[-1] == pytest.approx(-20.0 / 50.0, rel=0.05)  # θ → d/Kd


def test_nan_disturbance_estimate_gives_no_compensation_jump():
    """Asserts a NaN d̂f input is read as 0 and leaves the filter finite."""
    c = GravityCompensator()
    c.reset(CHAIR, DT)
    assert np.isfinite(c.total(float("nan")))
    assert np.isfinite(c.total(5.0))


class _Blocked:
    """An observer reading a chair held still (ω̂f = θ̂f = 0)."""

    omega_f = 0.0
    theta_f = 0.0
    d_f = 0.0


@pytest.mark.parametrize("tau", [0.0, 0.01])
def test_blocked_chair_compensation_stays_within_the_motor_limit_and_tracks_what_is_delivered(tau):
    """Asserts that with the chair held still under a 2 × 30 N·m push (assist 2 × 90 N·m) the
    compensation stays within ± peak per wheel, and that when nothing is delivered
    (``applied(0, 0)``) the nominal model stays within what the motors can make up,
    |ωn − ω̂f| ≤ 2·peak/Bd; without the anti-windup it runs away (u > 10 × peak after 1 s).

    """
    peak = CHAIR.peak_motor_torque_nm
    for anti_windup in (True, False):
        comp = GravityCompensator(GravityParams(anti_windup=anti_windup,
                                                derivative_filter_s=tau))
        comp.reset(CHAIR, DT)
        us, es = [], []
        for _ in range(1000):
            push, assist = np.array([[30.0, 30.0]]), np.array([[90.0, 90.0]])
            ul, _ = comp.torque(_Blocked(), push, assist)[0]
            comp.applied(np.zeros(1), np.zeros(1))
            us.append(ul)
            es.append(float(comp._wn[0]))
        if anti_windup:
            assert max(abs(u) for u in us) <= peak + 1e-9
            assert max(abs(e) for e in es) <= 2.0 * peak / comp.params.damping_nms + 1e-9
            assert comp._wn == 0.0 and comp._e_prev == 0.0  # nothing delivered: ωn = ω̂f
        else:
            assert us[-1] > 10.0 * peak


class _Rolling:
    """An observer reading a chair rolling back slowly (ω̂f = −0.3 rad/s)."""

    omega_f = -0.3
    theta_f = 0.0
    d_f = 0.0


@pytest.mark.parametrize("tau", [0.0, 0.01])
def test_back_calculation_makes_the_law_give_what_was_delivered(tau):
    """Asserts the closed form of the back-calculation at every step of a run in which the
    motors deliver 60 % of the compensation: after it Bd e + D = u_applied (1e-9 N·m), with
    D = τ/(τ+dt)·D₋₁ + Jd/(τ+dt)·(e − e₋₁) (τ = 0: Jd (e − e₋₁)/dt), e = ωn − ω̂f."""
    comp = GravityCompensator(GravityParams(derivative_filter_s=tau))
    comp.reset(CHAIR, DT)
    p = comp.params
    residues, delivered = [], []
    for k in range(300):
        d_prev = comp._d_term
        push = np.array([[10.0, 10.0] if k % 100 < 50 else [0.0, 0.0]])
        ul, ur = comp.torque(_Rolling(), push, np.array([[5.0, 5.0]]))[0]
        comp.applied(np.array([0.6 * ul]), np.array([0.6 * ur]))
        e = comp._e_prev
        d_term = (tau * d_prev + p.inertia_kgm2 * (e - comp._e_before)) / (tau + DT)
        residues.append(p.damping_nms * e + d_term - 0.6 * (ul + ur))
        delivered.append(0.6 * (ul + ur))
    assert max(abs(x) for x in residues) < 1e-9
    assert max(abs(x) for x in delivered) > 1.0  # the law was not trivially 0 = 0


class _Estimate:
    """An observer whose readings the test sets."""

    def __init__(self, omega_f: float) -> None:
        self.omega_f, self.theta_f, self.d_f = omega_f, 0.0, 0.0


@pytest.mark.parametrize("tau", [0.0, 0.01])
def test_a_nan_speed_estimate_gives_no_torque_and_is_not_carried_on(tau):
    """Asserts the direct form returns 0 for a NaN ω̂f and a finite torque two steps later
    (the derivative filter's state must not keep the NaN)."""
    comp = GravityCompensator(GravityParams(derivative_filter_s=tau))
    comp.reset(CHAIR, DT)
    none = np.zeros((1, 2))
    for w in (-0.2, -0.2, math.nan, -0.2, -0.2, -0.2):
        u = comp.torque(_Estimate(w), none, none)[0]
    assert np.isfinite(u).all() and abs(u[0]) > 0.0
    assert comp.torque(_Estimate(math.nan), none, none).tolist() == [[0.0, 0.0]]


def _exact_loop(bd: float, jd: float, dt: float, plant_inertia: float, steps: int) -> np.ndarray:
    """|ωf| of a plant 1/(J s + B) (J = plant_inertia) under the direct form, fed the exact
    speed and angle (no observer), from ωf = 1 rad/s, no clamp; rad/s per step."""
    from types import SimpleNamespace

    from controllers.linear_model import discretize_wheel

    comp = GravityCompensator(GravityParams(damping_nms=bd, inertia_kgm2=jd, anti_windup=False))
    comp.reset(CHAIR, dt)
    a, c, g_w, g_th = discretize_wheel(plant_inertia, B, dt)
    w, th, out = 1.0, 0.0, np.zeros(steps)
    for k in range(steps):
        ul, ur = comp.torque(SimpleNamespace(omega_f=w, theta_f=th), np.zeros((1, 2)),
                             np.zeros((1, 2)))[0]
        w, th = a * w + g_w * (ul + ur), th + c * w + g_th * (ul + ur)
        out[k] = abs(w)
    return out


def test_direct_form_refuses_gains_its_discrete_loop_cannot_carry():
    """Asserts the reset check on the direct form's discrete loop: at 50 Hz with Jd = 5 the
    largest accepted Bd (bisected) is refused 1 % above, accepted 1 % below, and there the
    loop on the nominal plant stays bounded (|ωf| ≤ its start, 8 s), as it does on a plant
    3 % inside the gain margin (inertia J/1.25·1.03), while 3 % outside it (J/1.25·0.97) it
    grows past 10× its start. So the poles the check computes are the implementation's.

    Before, Bd = 500 at 50 Hz and Bd = 1e4 at 1 kHz (limit cycles) were accepted.
    """
    from controllers.gravity import LOOP_GAIN_MARGIN, check_direct_loop

    dt, jd = 0.02, 5.0

    def accepted(bd):
        try:
            check_direct_loop(J, B, dt, bd, jd, 0.0)
        except ConfigError:
            return False
        return True

    lo, hi = 0.0, 1e4
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if accepted(mid) else (lo, mid)
    with pytest.raises(ConfigError, match="damping_nms"):
        GravityCompensator(GravityParams(damping_nms=1.01 * lo, inertia_kgm2=jd)).reset(CHAIR, dt)
    for bd, dt_ in ((500.0, 0.02), (1e4, 1e-3)):
        with pytest.raises(ConfigError, match="damping_nms"):
            GravityCompensator(GravityParams(damping_nms=bd)).reset(CHAIR, dt_)
    bd = 0.99 * lo
    assert np.max(_exact_loop(bd, jd, dt, J, 400)) <= 1.0 + 1e-9
    assert np.max(_exact_loop(bd, jd, dt, J / LOOP_GAIN_MARGIN * 1.03, 400)) <= 1.0 + 1e-9
    assert np.max(_exact_loop(bd, jd, dt, J / LOOP_GAIN_MARGIN * 0.97, 400)) > 10.0


def test_lateral_compensator_refuses_a_damping_its_discrete_loop_cannot_carry():
    """Asserts BdΔ = 1e4 N·m·s/rad at 1 kHz (loop gain dt·BdΔ/(Jf/2) ≈ 2: the discrete pole
    near 1 − 2 is outside the unit circle) is refused naming damping_nms, the default accepted."""
    from controllers.lateral import LateralCompensator, LateralParams

    LateralCompensator().reset(CHAIR, DT)
    with pytest.raises(ConfigError, match="damping_nms"):
        LateralCompensator(LateralParams(damping_nms=1e4)).reset(CHAIR, DT)
