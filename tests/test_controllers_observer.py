"""Tests of the observer's model, discretisation and Kalman filters (SPEC §3)."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest
from scipy.signal import cont2discrete

from controllers.kalman import SteadyStateKalman, TimeVaryingKalman
from controllers.linear_model import (
    ACC,
    D_F,
    ENC,
    OMEGA_F,
    THETA_F,
    THETA_P,
    AxisParameters,
    continuous_model,
    discretize,
    discretize_noise,
)
from controllers.measurements import read_measurements
from controllers.observer import (
    KalmanObserver,
    KalmanTuning,
    ObserverParams,
    build_differential_model,
    build_discrete_model,
)
from controllers.synthetic import LinearPlant, synthetic_chair
from wheelchair_core.errors import ConfigError

DT = 1e-3
CHAIR = synthetic_chair()
AXIS = AxisParameters.from_chair(CHAIR)


def test_wheel_axis_discretisation_matches_the_closed_form():
    """Asserts that the ZOH wheel-axis entries equal e^{−B dt/J} and (1 − e^{−B dt/J})/B."""
    A, B, _, _ = continuous_model(AXIS)
    F, G = discretize(A, B, DT)
    a = math.exp(-AXIS.wheel_damping_nms * DT / AXIS.wheel_inertia_kgm2)
    assert F[OMEGA_F, OMEGA_F] == pytest.approx(a, rel=1e-12)
    assert G[OMEGA_F, 0] == pytest.approx((1 - a) / AXIS.wheel_damping_nms, rel=1e-9)


def test_discretisation_equals_scipy_zoh():
    """Asserts that (F, G) equal scipy.signal.cont2discrete's ZOH result (independent code)."""
    A, B, C, D = continuous_model(AXIS)
    F, G = discretize(A, B, DT)
    Fs, Gs, *_ = cont2discrete((A, B, C, D), DT, method="zoh")
    np.testing.assert_allclose(F, Fs, rtol=0, atol=1e-12)
    np.testing.assert_allclose(G, Gs, rtol=0, atol=1e-12)


def test_van_loan_noise_equals_the_integral():
    """Asserts that Qd equals ∫ e^{Aτ} Qc e^{Aᵀτ} dτ by Simpson quadrature (error ≪ 1e-6)."""
    A, _, _, _ = continuous_model(AXIS)
    Qc = KalmanTuning().process_density()
    Qd = discretize_noise(A, Qc, DT)
    taus = np.linspace(0.0, DT, 201)
    from scipy.integrate import simpson
    from scipy.linalg import expm

    vals = np.array([expm(A * t) @ Qc @ expm(A * t).T for t in taus])
    ref = simpson(vals, x=taus, axis=0)
    np.testing.assert_allclose(Qd, ref, rtol=1e-6, atol=1e-12 * np.abs(ref).max())


def test_relative_encoder_row_adds_the_pitch_and_paper_row_does_not():
    """Asserts that y_enc = θf + θp (relative) and y_enc = θf (paper's eq. 5)."""
    _, _, C_rel, _ = continuous_model(AXIS, "relative")
    _, _, C_pap, _ = continuous_model(AXIS, "paper")
    assert C_rel[ENC, THETA_F] == 1.0 and C_rel[ENC, THETA_P] == 1.0
    assert C_pap[ENC, THETA_P] == 0.0
    assert C_rel[ACC, D_F] == pytest.approx(AXIS.wheel_radius_m / AXIS.wheel_inertia_kgm2)


@pytest.mark.parametrize("form", ["relative", "paper"])
def test_steady_state_gain_equals_converged_filterpy_gain(form):
    """Asserts that the DARE gain equals filterpy's gain after 5 s of updates (rel. 1e-6)."""
    model = build_discrete_model(AXIS, KalmanTuning(), form, DT)
    ss = SteadyStateKalman(*model)
    tv = TimeVaryingKalman(*model, P0=np.eye(6))
    z = np.zeros(3)
    for _ in range(5000):
        tv.step(0.0, z)
    np.testing.assert_allclose(tv.gain, ss.gain, rtol=1e-6, atol=1e-9 * np.abs(ss.gain).max())


def _run_observer(mode: str, seconds: float = 3.0, nan_gyro: tuple[float, float] | None = None):
    plant = LinearPlant(CHAIR, DT, gyro_std=0.005, accel_std=0.05, counts_per_rev=4096, seed=3)
    obs = KalmanObserver(ObserverParams(mode=mode))
    obs.reset(CHAIR, DT)
    errs, covs, flags = [], [], []
    n = int(seconds / DT)
    for k in range(n):
        t = k * DT
        push = (8.0, 8.0) if 0.5 <= t < 1.0 else (0.0, 0.0)
        d_f = -20.0 if t >= 1.5 else 0.0  # a slope appears at 1.5 s
        d_p = 5.0 * math.sin(2 * math.pi * 0.5 * t)
        ob = plant.observe()
        if nan_gyro and nan_gyro[0] <= t < nan_gyro[1]:
            ob["gyro"] = np.array([0.0, np.nan, 0.0])
        m = read_measurements(ob)
        obs.step(m, plant.last_u, 0.0)
        errs.append(obs.state - plant.x)
        if mode == "time_varying":
            covs.append(obs.mean_filter[0].P.copy())
        flags.append(obs.missing[0])
        plant.step(np.zeros(2), push, d_f, d_p)
    return np.array(errs), covs, np.array(flags)


@pytest.mark.parametrize("mode", ["steady_state", "time_varying"])
def test_observer_converges_on_data_from_the_linear_model(mode):
    """Asserts that after 1 s the errors stay within 5σ of the steady-state posterior."""
    errs, _, _ = _run_observer(mode)
    model = build_discrete_model(AXIS, KalmanTuning(), "relative", DT)
    sigma = np.sqrt(np.diag(SteadyStateKalman(*model).P))
    late = errs[1000:]
    # disturbance steps are rare events outside the random-walk model: skip 0.2 s after each
    t = np.arange(len(errs)) * DT
    quiet = ~(((t >= 1.5) & (t < 1.7)) | ((t >= 0.5) & (t < 0.7)) | ((t >= 1.0) & (t < 1.2)))
    late = errs[quiet & (t >= 1.0)]
    assert np.all(np.abs(late[:, [0, 1, 2, 5]]) < 5 * sigma[[0, 1, 2, 5]] + 1e-4)
    # and the slope's disturbance is found without bias: mean error over the last 0.5 s below
    # 5 % of the 20 N·m step (the per-sample noise of d̂f is ≈ 1.5 N·m, from σ_acc·Jf/R)
    assert abs(errs[-500:, D_F].mean()) < 0.05 * 20.0


def test_steady_state_and_time_varying_filters_agree_after_convergence():
    """Asserts that both modes give the same θ̂p, ω̂f, d̂f within 1 % of their ranges after 3 s.

    3 s: the slowest estimator pole (accelerometer correction of θ̂p) is at ≈ 0.4 Hz, so the
    different initial covariances are forgotten (e^{-3/0.4} ≈ 6e-4).
    """
    a, _, _ = _run_observer("steady_state", seconds=4.0)
    b, _, _ = _run_observer("time_varying", seconds=4.0)
    for i, rng in ((THETA_P, 0.05), (OMEGA_F, 1.0), (D_F, 20.0)):
        assert np.max(np.abs(a[3000:, i] - b[3000:, i])) < 0.01 * rng


@pytest.mark.parametrize("mode", ["steady_state", "time_varying"])
def test_nan_gyro_is_treated_as_missing_and_never_poisons_the_state(mode):
    """Asserts that a 0.3 s gyro dropout keeps the state finite, flags it, and P stays SPD."""
    errs, covs, flags = _run_observer(mode, seconds=2.0, nan_gyro=(1.2, 1.5))
    t = np.arange(len(errs)) * DT
    assert np.all(np.isfinite(errs))
    assert flags[(t >= 1.2) & (t < 1.5)].all() and not flags[t < 1.2].any()
    # estimates remain usable through the dropout: accelerometer and encoder still inform θp
    assert np.max(np.abs(errs[(t >= 1.2) & (t < 1.6), THETA_P])) < 0.01
    for P in covs:
        np.testing.assert_array_equal(P, P.T)
        assert np.linalg.eigvalsh(P).min() > 0.0


def test_all_measurements_missing_is_a_pure_prediction():
    """Asserts that with every channel NaN the steady-state filter does x = F x + G u exactly."""
    F, G, H, D, Q, R = build_discrete_model(AXIS, KalmanTuning(), "relative", DT)
    ss = SteadyStateKalman(F, G, H, D, Q, R)
    x0 = np.array([0.1, 1.0, 0.05, 2.0, 3.0, -4.0])
    ss.initialise(x0)
    ss.step(7.0, np.full(3, np.nan))
    np.testing.assert_allclose(ss.x, F @ x0 + G[:, 0] * 7.0, rtol=1e-14)
    assert ss.valid_mask == 0


def test_observer_params_reject_unknown_choices():
    """Asserts that a bad encoder form or mode raises ConfigError naming the field."""
    with pytest.raises(ConfigError, match="encoder_form"):
        ObserverParams(encoder_form="absolute")
    with pytest.raises(ConfigError, match="mode"):
        ObserverParams(mode="fast")
    with pytest.raises(ConfigError, match="gyro_noise_rad_s"):
        KalmanTuning(gyro_noise_rad_s=-1.0)


def _reference_step(F, G, H, D, K, x, u, z):
    """Textbook one-step filter: predict x = F x + G u, then x += K (z − H x − D u)."""
    x = F @ x + G[:, 0] * u
    return x + K @ (z - H @ x - D[:, 0] * u)


@pytest.mark.parametrize("form", ["relative", "paper"])
def test_steady_state_step_equals_the_textbook_predict_update_recursion(form):
    """Asserts the generic steady-state step equals predict + update with the DARE gain (1e-12).

    Random torques and measurements over 2000 steps, with a NaN gyro every 97th step (the
    masked update, with the gain of the valid subset, must also match the reference).
    """
    F, G, H, D, Q, R = build_discrete_model(AXIS, KalmanTuning(), form, DT)
    ss = SteadyStateKalman(F, G, H, D, Q, R)
    rng = np.random.default_rng(7)
    x = rng.normal(size=6)
    ss.initialise(x)
    K = ss.gain
    S = ss.prior_covariance
    for k in range(2000):
        u = rng.normal(scale=20.0)
        z = rng.normal(size=3) * (0.5, 3.0, 2.0)
        if k % 97 == 0:  # gyro missing: gain of the encoder + accelerometer subset
            z[0] = np.nan
            Hr, Rr = H[1:], R[1:, 1:]
            Kr = S @ Hr.T @ np.linalg.inv(Hr @ S @ Hr.T + Rr)
            x = F @ x + G[:, 0] * u
            x = x + Kr @ (z[1:] - Hr @ x - D[1:, 0] * u)
        else:
            x = _reference_step(F, G, H, D, K, x, u, z)
        ss.step(u, z)
        got = ss.x
        np.testing.assert_allclose(got, x, rtol=1e-12, atol=1e-12 * (1 + np.abs(x).max()))


def test_steady_state_differential_step_equals_the_textbook_recursion():
    """Asserts the 3-state generic step equals predict + update with its DARE gain."""
    F, G, H, D, Q, R = build_differential_model(AXIS, KalmanTuning(), DT)
    ss = SteadyStateKalman(F, G, H, D, Q, R)
    rng = np.random.default_rng(8)
    x = np.zeros(3)
    for _ in range(2000):
        u, z = rng.normal(scale=5.0), rng.normal(size=1)
        x = _reference_step(F, G, H, D, ss.gain, x, u, z)
        ss.step(u, z)
        got = ss.x
        np.testing.assert_allclose(got, x, rtol=1e-12, atol=1e-12 * (1 + np.abs(x).max()))


class _ReferencePaperController:
    """The paper controller written plainly on numpy arrays (textbook recursions, no fusion).

    Observer: predict + update with the DARE gains; gravity: direct 2-DOF form
    u = Bd e + Jd ė, e = ωn − ω̂f, (ωn, θn) = Pn driven by r; lateral: τΔ = KΔ (θnΔ − θ̂Δ)
    + BΔ (ωnΔ − ω̂Δ), PnΔ driven by the soft-thresholded rΔ; assistance: eq. 8 lags times the
    α law; clip to the peak torque.
    """

    def __init__(self, chair, dt):
        from controllers.assistance import PhasePlaneRatio, PowerAssist
        from controllers.gravity import GravityParams
        from controllers.lateral import LateralParams

        self.mean = build_discrete_model(AXIS, KalmanTuning(), "relative", dt)
        self.diff = build_differential_model(AXIS, KalmanTuning(), dt)
        self.K = SteadyStateKalman(*self.mean).gain
        self.Kd = SteadyStateKalman(*self.diff).gain
        self.assist = PowerAssist(PhasePlaneRatio())
        self.assist.reset(chair, dt)
        self.g, self.lat = GravityParams(), LateralParams()
        J, B = chair.wheel_axis_inertia_kgm2, chair.wheel_axis_damping_nms
        self.Fg, Gg = discretize(np.array([[-B / J, 0.0], [1.0, 0.0]]),
                                 np.array([[1.0 / J], [0.0]]), dt)
        self.Gg = Gg[:, 0]
        j, b = J / 2, B / 2 + self.lat.nominal_damping_nms
        self.Fl, Gl = discretize(np.array([[-b / j, 0.0], [1.0, 0.0]]),
                                 np.array([[1.0 / j], [0.0]]), dt)
        self.Gl = Gl[:, 0]
        self.dt, self.peak, self.chair = dt, chair.peak_motor_torque_nm, chair
        self.x = self.xd = self.xn = self.xl = None
        self.prev, self.e_prev, self.rg, self.rl = np.zeros(2), 0.0, 0.0, 0.0

    def act(self, ob):
        m = read_measurements(ob)
        push = np.array(m.push)
        tl, tr = push + self.prev
        enc, encd = np.mean(m.encoder), 0.5 * (m.encoder[0] - m.encoder[1])
        z = np.array([m.gyro_pitch_rate, enc, m.accel_forward])
        if self.x is None:
            th = np.arcsin(m.accel_forward / AXIS.gravity_m_s2)
            self.x = np.array([m.gyro_pitch_rate, 0.0, th, enc - th, 0.0, 0.0])
            self.xd = np.array([0.0, encd, 0.0])
        else:
            self.x = _reference_step(*self.mean[:4], self.K, self.x, tl + tr, z)
            self.xd = _reference_step(*self.diff[:4], self.Kd, self.xd, 0.5 * (tl - tr),
                                      np.array([encd]))
        est = SimpleNamespace(theta_p=self.x[THETA_P], omega_p=self.x[0])
        assist = self.assist.torque(push[None], est)[0]
        if self.xn is None:
            self.xn = np.array([self.x[OMEGA_F], self.x[THETA_F]])
            self.xl = np.array([0.0, self.xd[1]])
        else:
            self.xn = self.Fg @ self.xn + self.Gg * (push.sum() + self.rg)
            rd = 0.5 * (push[0] - push[1]) + self.rl
            db = self.lat.reference_deadband_nm
            rd = np.sign(rd) * max(0.0, abs(rd) - db)  # soft threshold
            self.xl = self.Fl @ self.xl + self.Gl * rd
        self.rg, self.rl = assist.sum(), 0.5 * (assist[0] - assist[1])
        e = self.xn[0] - self.x[OMEGA_F]
        ug = self.g.damping_nms * e + self.g.inertia_kgm2 * (e - self.e_prev) / self.dt
        self.e_prev = e
        ul = (self.lat.stiffness_nm_rad * (self.xl[1] - self.xd[1])
              + self.lat.damping_nms * (self.xl[0] - self.xd[0]))
        comp = 0.5 * ug + np.array([ul, -ul])
        comp = np.where(comp > 0.0, self.assist.safety[0] * comp, comp)  # the anti-tip gate
        u = assist + comp
        self.prev = np.clip(u, -self.peak, self.peak)
        return self.prev


def test_paper_controller_commands_the_torques_of_a_plain_reference():
    """Asserts the paper controller equals a plain numpy reference to 1e-9 N·m.

    Same observation stream (the linear plant with noise, a 1024-count encoder, pushes of
    unequal sides, a slope from 1.5 s) for 4 s; 1e-9 N·m: only floating-point summation order
    differs (BLAS products against the batch's fixed-order sums), ≈ 1e-13 relative per step.
    The reference is the paper's laws, so the unit's additions (assisted-speed limit,
    anti-windup) are off; they have their own tests (test_controllers_assistance,
    test_controllers_gravity).
    """
    from controllers import make_controller

    plant = LinearPlant(CHAIR, DT, gyro_std=0.005, accel_std=0.05, counts_per_rev=1024, seed=5)
    fast = make_controller("paper", CHAIR, DT, speed_limit=False, anti_windup=False)
    ref = _ReferencePaperController(CHAIR, DT)
    worst = 0.0
    for k in range(4000):
        ob = plant.observe()
        a, b = fast.act(ob), ref.act(ob)
        worst = max(worst, float(np.max(np.abs(a - b))))
        push = (10.0, 8.0) if (k // 700) % 2 else (0.0, 0.0)
        plant.step(b, push, d_f=-20.0 if k * DT >= 1.5 else 0.0)
    assert np.max(np.abs(plant.x)) > 1.0  # the run did move the chair
    assert worst < 1e-9
    rec = fast.record
    assert rec.d_f == pytest.approx(ref.x[D_F], abs=1e-9)
    assert rec.torque_total == pytest.approx(tuple(ref.prev), abs=1e-9)
