"""Tests of eq. 8 (switched lag), eq. 9 (α law), the phase-plane regions and the baselines."""

from __future__ import annotations

import math

import numpy as np
import pytest

from controllers import as_policy, make_controller
from controllers.assistance import (
    AssistSpeedLimit,
    ConstantRatio,
    LagParams,
    PowerAssist,
    SwitchedLag,
)
from controllers.phase_plane import alpha_law, region
from controllers.speed import EncoderSpeed
from controllers.synthetic import synthetic_chair
from wheelchair_core.errors import ConfigError

DT = 1e-3
CHAIR = synthetic_chair()
K = CHAIR.k_rad_s


def _obs(push=(10.0, 10.0), gyro_pitch=0.0, accel_x=0.0, enc=(0.0, 0.0)):
    return {"encoder": np.array(enc), "gyro": np.array([0.0, -gyro_pitch, 0.0]),
            "accelerometer": np.array([accel_x, 0.0, 9.81]), "pushrim_torque": np.array(push)}


PHIS = np.linspace(-0.6, 0.3, 37)
OMEGAS = np.linspace(-3.0, 3.0, 61)


@pytest.mark.parametrize("beta", [0.5, 3.0])
def test_alpha_is_bounded_by_zero_and_alpha_max(beta):
    """Asserts that 0 ≤ α ≤ α_max over the whole (φ, ωp) grid."""
    a = np.array([[alpha_law(p, w, 3.0, beta) for w in OMEGAS] for p in PHIS])
    assert a.min() >= 0.0 and a.max() <= 3.0


def test_alpha_is_non_increasing_in_pitch_rate_in_normal_stance():
    """Asserts that α(φ, ωp) never increases with ωp for every φ < 0."""
    for p in PHIS[PHIS < 0]:
        a = np.array([alpha_law(p, w, 3.0, 3.0) for w in OMEGAS])
        assert np.all(np.diff(a) <= 0.0)


def test_alpha_limits_at_the_region_boundaries():
    """Asserts α = α_max at ωp ≤ 0, → 0 as φ → 0⁻ with ωp > 0, = 0 for φ ≥ 0 and NaN."""
    assert alpha_law(-0.3, 0.0, 2.5, 3.0) == 2.5
    assert alpha_law(-0.3, -1.0, 2.5, 3.0) == 2.5
    assert alpha_law(-1e-6, 0.1, 2.5, 3.0) < 1e-100
    assert alpha_law(0.0, -1.0, 2.5, 3.0) == 0.0
    assert alpha_law(0.1, 0.0, 2.5, 3.0) == 0.0
    assert alpha_law(math.nan, 0.0, 2.5, 3.0) == 0.0
    assert alpha_law(-0.3, math.nan, 2.5, 3.0) == 0.0
    # eq. 9 itself in the interior: α_max·exp(β ωp/φ)
    assert alpha_law(-0.2, 0.5, 3.0, 3.0) == pytest.approx(3.0 * math.exp(3.0 * 0.5 / -0.2))


def test_regions_follow_the_separatrix():
    """Asserts A/B/C on points either side of ω = −kφ and of ωp = 0."""
    assert region(-0.3, -0.5, K) == "A"
    assert region(-0.3, 0.5, K) == "B"
    assert region(-0.3, 0.3 * K + 0.01, K) == "C"
    assert region(-0.3, 0.3 * K - 0.01, K) == "B"
    assert region(0.1, -0.1 * K - 0.01, K) == "A"  # past the balance point but falling back
    assert region(0.1, -0.1 * K + 0.01, K) == "C"
    assert region(0.0, 1e-9, K) == "C"  # at the balance point, any nose-up rate goes over


def test_controller_regions_are_the_env_truth_regions():
    """Asserts that the controllers' region is the env's classify_region (one implementation)."""
    from wheelchair_core.phase_plane import classify_region

    assert region is classify_region


@pytest.mark.parametrize("tau_rise,tau_fall", [(0.08, 1.0), (0.02, 0.5)])
def test_lag_step_response_matches_the_rise_and_fall_exponentials(tau_rise, tau_fall):
    """Asserts that the lag output equals 1 − e^{−t/τrise} on, then e^{−t/τfall} off (1e-12)."""
    lag = SwitchedLag(LagParams(tau_rise, tau_fall), DT)
    n_on = 500
    on = np.array([lag.step(5.0) for _ in range(n_on)]) / 5.0  # above the switch deadband
    t = (np.arange(n_on) + 1) * DT  # push held over the period ending at each sample
    np.testing.assert_allclose(on, 1 - np.exp(-t / tau_rise), atol=1e-12)
    y0 = on[-1]
    off = np.array([lag.step(0.0) for _ in range(2000)]) / 5.0
    t = (np.arange(2000) + 1) * DT
    np.testing.assert_allclose(off, y0 * np.exp(-t / tau_fall), atol=1e-12)


def test_lag_responds_fast_to_an_opposite_push():
    """Asserts that reversing the push (braking) uses the rise time constant."""
    lag = SwitchedLag(LagParams(0.08, 1.0), DT)
    for _ in range(2000):
        lag.step(10.0)
    y = [lag.step(-10.0) for _ in range(80)]
    # after one rise time constant: 10 − 20(1 − e^{−1}) ≈ −2.64
    assert y[-1] == pytest.approx(10 - 20 * (1 - math.exp(-1)), rel=1e-3)


def test_conventional_unit_ignores_pitch_and_slope():
    """Asserts that the conventional torque is identical with level, pitched or sloped readings."""
    outs = []
    for gyro, acc in [(0.0, 0.0), (2.0, 0.0), (0.0, 3.0), (-1.0, -2.0)]:
        c = make_controller("conventional", CHAIR, DT, alpha=2.0)
        outs.append(np.array([c.act(_obs(gyro_pitch=gyro, accel_x=acc)) for _ in range(50)]))
    for o in outs[1:]:
        np.testing.assert_array_equal(o, outs[0])
    # and it is α times the lagged push: 2 × 10 (1 − e^{−50 dt/0.08})
    assert outs[0][-1, 0] == pytest.approx(20 * (1 - math.exp(-0.05 / 0.08)), rel=1e-9)


def test_paper_controller_cuts_assist_when_pitch_rate_heads_for_the_balance_point():
    """Asserts that a nose-up pitch rate lowers α below the conventional ratio and marks B/C."""
    c = make_controller("paper", CHAIR, DT, gravity=False, lateral=False)
    c.act(_obs())
    for _ in range(20):
        c.act(_obs(gyro_pitch=1.5))
    rec = c.record
    assert rec.omega_p > 1.0
    assert rec.alpha == pytest.approx(alpha_law(rec.phi, rec.omega_p, 3.0, 3.0), rel=1e-12)
    assert rec.alpha < 0.5 * 3.0
    assert rec.region in ("B", "C")


def test_none_controller_gives_zero_torque():
    """Asserts that the 'none' baseline commands 0 N·m whatever the push."""
    c = make_controller("none", CHAIR, DT)
    assert np.all(c.act(_obs(push=(30.0, -5.0))) == 0.0)


def test_policy_converts_torque_to_clipped_action_fractions():
    """Asserts that as_policy divides by the peak torque and clips to [−1, 1]."""
    pol = as_policy(make_controller("conventional", alpha=3.0), CHAIR, DT)
    a = None
    for _ in range(3000):
        a = pol(_obs(push=(30.0, 5.0)))
    assert a.dtype == np.float32
    assert a[0] == pytest.approx(1.0)  # 90 N·m → clipped
    assert a[1] == pytest.approx(3.0 * 5.0 / 40.0, rel=1e-4)


def test_factory_rejects_unknown_names_and_parameters():
    """Asserts that ConfigError names the bad controller or parameter and lists allowed ones."""
    with pytest.raises(ConfigError, match="controller"):
        make_controller("pid")
    with pytest.raises(ConfigError, match=r"paper\.gain"):
        make_controller("paper", gain=1.0)
    with pytest.raises(ConfigError, match="beta"):
        make_controller("paper", beta=-1.0)


def test_rim_noise_during_the_fade_does_not_select_the_rise_time_constant():
    """Asserts a fading lag fed 0.2 N·m noise decays with τfall (within 3 %), not faster.

    Without the switch deadband each noise sample opposite to the fading output took a rise-τ
    step (fade ≈ 2·τrise = 0.16 s instead of 1 s). 3 %: the noise (σ 0.2 N·m, lagged by 1 s)
    moves the output by ≈ 0.2·√(dt/2τ) ≈ 5e-3 N·m against a 3.7 N·m value after 1 s.
    """
    lag = SwitchedLag(LagParams(0.08, 1.0), DT)
    for _ in range(2000):
        lag.step(10.0)
    y0 = lag.y
    rng = np.random.default_rng(0)
    for x in rng.normal(scale=0.2, size=1000):
        lag.step(float(x))
    assert lag.y == pytest.approx(y0 * math.exp(-1.0), rel=0.03)


def test_power_assist_wheels_are_independent_switched_lags():
    """Asserts that each wheel of PowerAssist is its own eq. 8 lag: with α = 1 (a constant
    ratio: 1·y = y exactly), no speed limit and no monotone fade, the (left, right) assist of
    pushes that cross the switch deadband, reverse and fade, different on the two wheels, is
    exactly what one SwitchedLag per wheel gives (the other wheel's push does not enter)."""
    params = LagParams(monotone_fade=False)
    pa = PowerAssist(ConstantRatio(1.0), params)
    pa.reset(CHAIR, DT)
    lags = SwitchedLag(params, DT), SwitchedLag(params, DT)
    rng = np.random.default_rng(3)
    pushes = np.repeat(rng.normal(scale=8.0, size=(60, 2)), 50, axis=0)
    pushes += rng.normal(scale=0.3, size=pushes.shape)
    for xl, xr in pushes.tolist():
        got = pa.torque(np.array([[xl, xr]]), None)[0]
        assert got.tolist() == [float(lags[0].step(xl)), float(lags[1].step(xr))]


class _ScriptedRatio:
    """A ratio law that returns the α values it is given, in order (α_max = 3)."""

    max_ratio = 3.0

    def __init__(self, alphas):
        self._alphas = iter(alphas)

    def reset(self, chair) -> None:
        """Nothing to take from the chair."""

    def ratio(self, estimate) -> float:
        """The next scripted α."""
        return next(self._alphas)


def test_assist_cut_by_the_law_does_not_come_back_after_the_push():
    """Asserts that during the fade an α back at α_max leaves the assist at its cut value, and
    that without the monotone fade the withheld assist returns (the lift-holding failure).

    Push 10 N·m for 0.5 s, then 0; α = 3, except 0.3 over the last 0.1 s of the push and the
    first 0.1 s of the fade, then 3 again.
    """
    outs = {}
    for monotone in (True, False):
        alphas = [3.0] * 400 + [0.3] * 200 + [3.0] * 400
        pa = PowerAssist(_ScriptedRatio(alphas), LagParams(monotone_fade=monotone))
        pa.reset(CHAIR, DT)
        pushes = [10.0] * 500 + [0.0] * 500
        outs[monotone] = np.array([pa.torque(np.array([[p, p]]), None)[0, 0] for p in pushes])
    cut = outs[True][599]
    assert np.all(outs[True][600:] <= cut + 1e-12)
    assert np.all(np.diff(outs[True][500:]) <= 1e-12)  # the fade only shrinks
    assert outs[False][600] > 5.0 * cut  # the law's cut undone by the lag's memory
    assert outs[True][:500] == pytest.approx(outs[False][:500])  # the push itself is unchanged


class _FixedCompensator:
    name = "lateral"

    def reset(self, chair, dt: float) -> None:
        """Nothing to prepare."""

    def torque(self, estimate, push, assist):
        """+5 N·m left, −5 N·m right, (N, 2) for the one chair."""
        return np.array([[5.0, -5.0]])


def test_gate_scales_forward_compensation_by_the_safety_factor_and_keeps_braking():
    """Asserts the left (+5 N·m) compensation becomes s·5 and the right (−5 N·m) stays, with
    s = α/α_max = 0.2; with the gate off both pass unchanged."""
    from controllers.composed import PaperController
    from controllers.observer import KalmanObserver

    for gate, expect in ((True, (0.2 * 5.0, -5.0)), (False, (5.0, -5.0))):
        pa = PowerAssist(_ScriptedRatio([0.6] * 10), LagParams())
        c = PaperController(KalmanObserver(), pa, [_FixedCompensator()], gate_compensators=gate)
        c.reset(CHAIR, DT)
        u = c.act(_obs(push=(0.0, 0.0)))
        assert tuple(u) == pytest.approx(expect, abs=1e-12)
        assert c.record.torque_lateral == pytest.approx(expect, abs=1e-12)


def test_speed_limit_factor_is_the_linear_taper():
    """Asserts g(v) = 1 up to v₁, (v₂ − |v|)/(v₂ − v₁) between, 0 from v₂ (either sign, NaN → 0)."""
    lim = AssistSpeedLimit(full_assist_below_m_s=1.2, no_assist_above_m_s=1.67)
    for v in (0.0, 0.5, 1.2, -1.2):
        assert lim.factor(v) == 1.0
    for v in (1.3, 1.435, 1.6, -1.435):
        assert lim.factor(v) == pytest.approx((1.67 - abs(v)) / 0.47, rel=1e-12)
    assert lim.factor(1.435) == pytest.approx(0.5, rel=1e-12)
    for v in (1.67, 2.0, -5.0, math.nan):
        assert lim.factor(v) == 0.0
    with pytest.raises(ConfigError, match="no_assist_above_m_s"):
        AssistSpeedLimit(full_assist_below_m_s=1.5, no_assist_above_m_s=1.5)


def test_speed_limit_cuts_assist_along_the_motion_and_keeps_assisted_braking():
    """Asserts that at 1.435 m/s (g = 0.5) a forward push's assist halves, a braking push's
    assist is unchanged, and that backward the roles swap; α (the law's ratio) is untouched."""
    def assist(push, v):
        pa = PowerAssist(ConstantRatio(3.0), LagParams(), AssistSpeedLimit())
        pa.reset(CHAIR, DT)
        for _ in range(100):
            out = pa.torque(np.array([[push, push]]), None, np.array([v]))
        return float(out[0, 0]), pa

    free, _ = assist(10.0, 0.0)
    assert free == pytest.approx(30.0 * (1 - math.exp(-0.1 / 0.08)), rel=1e-12)
    fwd, pa = assist(10.0, 1.435)
    assert fwd == pytest.approx(0.5 * free, rel=1e-12)
    assert pa.alpha[0] == 3.0 and pa.speed_factor[0] == pytest.approx(0.5)
    assert assist(-10.0, 1.435)[0] == pytest.approx(-free, rel=1e-12)  # braking kept
    assert assist(-10.0, -1.435)[0] == pytest.approx(-0.5 * free, rel=1e-12)
    assert assist(10.0, -1.435)[0] == pytest.approx(free, rel=1e-12)
    assert assist(10.0, 2.0)[0] == 0.0


def test_encoder_speed_converges_to_the_quantised_speed_with_its_time_constant():
    """Asserts the filtered speed of a 1024-count encoder at 1.5 m/s is within 0.03 m/s of it
    after 5 τ, and at 1 τ is 1 − e⁻¹ of it (5 %), τ = 1/(2π·2 Hz).

    0.03 m/s: the count noise left by the filter, ≈ q·R/τ = 6.1e-3·0.305/0.08 = 0.023 m/s.
    5 % at 1 τ: that noise against a 0.95 m/s value.
    """
    sp = EncoderSpeed()
    sp.reset(CHAIR, DT)
    q = 2 * math.pi / 1024
    w = 1.5 / CHAIR.wheel_radius_m
    tau = 1.0 / (2 * math.pi * 2.0)
    out = []
    for k in range(round(6 * tau / DT) + 1):
        theta = q * math.floor(w * k * DT / q)
        out.append(float(sp.update(np.array([[theta, theta]]))[0]))
    assert out[0] == 0.0  # the first reading: at rest
    assert out[round(tau / DT)] == pytest.approx(1.5 * (1 - math.exp(-1)), rel=0.05)
    assert max(abs(v - 1.5) for v in out[round(5 * tau / DT):]) < 0.03
    # a missing reading holds the value, the next one differences over the whole gap
    held = sp.update(np.array([[math.nan, math.nan]]))[0]
    assert held == out[-1]
    k = len(out) + 1
    theta = q * math.floor(w * k * DT / q)
    assert abs(sp.update(np.array([[theta, theta]]))[0] - 1.5) < 0.03


class _RegionC:
    """An estimate past the balance point (φ̂ = +0.05 rad), pitching nose-up."""

    def __init__(self, chair):
        self.theta_p = chair.theta_tip_rad + 0.05
        self.omega_p = 0.5


@pytest.mark.parametrize("alpha_max", [0.0, 3.0])
def test_safety_factor_is_zero_past_the_balance_point_whatever_alpha_max(alpha_max):
    """Asserts that the phase-plane law's safety factor (which gates the compensators) is 0 in
    region C and 1 in normal stance for α_max = 0 (no assistance) as for α_max = 3.

    With α_max = 0 the earlier s = α/α_max fell back to 1 and the compensators drove the
    chair over the balance point at full torque.
    """
    from types import SimpleNamespace

    from controllers.assistance import PhasePlaneRatio, PhasePlaneRatioParams

    pa = PowerAssist(PhasePlaneRatio(PhasePlaneRatioParams(alpha_max=alpha_max)))
    pa.reset(CHAIR, DT)
    pa.torque(np.zeros((1, 2)), _RegionC(CHAIR))
    assert pa.safety.tolist() == [0.0]
    pa.torque(np.zeros((1, 2)), SimpleNamespace(theta_p=CHAIR.theta_tip_rad - 0.3, omega_p=0.0))
    assert pa.safety.tolist() == [1.0]


@pytest.mark.parametrize("law", ["phase_plane", "constant"])
def test_with_alpha_max_zero_no_forward_compensation_passes_the_gate_in_region_c(law):
    """Asserts that with α_max = 0 (and the constant law, whose ratio ignores pitch) a forward
    compensation (+5 N·m left) is cut to 0 in region C while the braking one (−5 N·m) passes.

    Before, s = α/α_max fell back to 1 for α_max = 0 and a constant ratio always gave 1.
    """
    from controllers.assistance import PhasePlaneRatio, PhasePlaneRatioParams
    from controllers.composed import PaperController

    ratio = PhasePlaneRatioParams(alpha_max=0.0)
    rl = PhasePlaneRatio(ratio) if law == "phase_plane" else ConstantRatio(0.0)
    c = PaperController(_StaticObserver(_RegionC(CHAIR)), PowerAssist(rl),
                        [_FixedCompensator()],
                        gate_law=None if law == "phase_plane" else PhasePlaneRatio(ratio))
    c.reset(CHAIR, DT)
    assert tuple(c.act(_obs(push=(0.0, 0.0)))) == (0.0, -5.0)
    if law == "constant":  # the factory gives the constant law the same eq. 9 gate
        assert isinstance(make_controller("paper", law=law).gate_law, PhasePlaneRatio)


class _StaticObserver:
    """A stand-in observer whose estimate is fixed (pitch only; nothing else is read here)."""

    def __init__(self, est):
        self.theta_p, self.omega_p = est.theta_p, est.omega_p

    def reset(self, chair, dt: float) -> None:
        """Nothing to prepare."""

    def update(self, *args) -> None:
        """The estimate stays where it is."""


def test_recorded_parts_add_up_to_the_applied_torque_when_the_motors_saturate():
    """Asserts that with a push held at 25 N·m (α = 3: 75 N·m of assist asked, 40 N·m possible)
    the recorded assist, gravity and lateral torques add up to the recorded total on each
    wheel (1e-9 N·m: rounding of the shares), and that the commanded assist is kept apart.

    Before, torque_assist was the commanded 73 N·m next to a total of 40.
    """
    c = make_controller("paper", CHAIR, DT)
    for _ in range(1000):
        c.act(_obs(push=(25.0, 25.0)))
    rec = c.record
    assert rec.saturated
    assert rec.torque_assist_commanded[0] > CHAIR.peak_motor_torque_nm + 10.0
    for i in (0, 1):
        parts = rec.torque_assist[i] + rec.torque_gravity[i] + rec.torque_lateral[i]
        assert parts == pytest.approx(rec.torque_total[i], abs=1e-9)


@pytest.mark.parametrize("name,value", [("gravity", "False"), ("lateral", "no"),
                                        ("gate_compensators", 0), ("tuning", {"q": 1.0})])
def test_factory_refuses_non_bool_switches_and_a_tuning_that_is_not_a_kalman_tuning(name, value):
    """Asserts that make_controller('paper') raises ConfigError naming the parameter at
    construction for a switch that is not a bool (a string "False" is truthy and switched the
    part on) and for a tuning that is not a KalmanTuning (a dict failed only at reset)."""
    with pytest.raises(ConfigError, match=rf"paper\.{name}"):
        make_controller("paper", **{name: value})


def test_the_paper_assistance_is_eq_9_looked_up_at_each_step(monkeypatch):
    """Asserts that replacing ``controllers.phase_plane.alpha_law`` (eq. 9) by zeros makes the
    paper controller's assistance vanish on a push sequence (assist torque exactly 0 at every
    step, α = 0), where the real eq. 9 gives tens of N·m; the replacement takes effect at the
    next step of a controller already reset (eq. 9 exists once and is looked up each step)."""
    import controllers.phase_plane as pp

    pushes = [(15.0, 12.0)] * 200 + [(0.0, 0.0)] * 100

    def assist_run(ctrl, steps):
        out = []
        for p in steps:
            ctrl.act(_obs(push=p))
            out.append(ctrl.record.torque_assist)
        return np.array(out)

    ctrl = make_controller("paper", CHAIR, DT, gravity=False, lateral=False)
    real = assist_run(ctrl, pushes[:150])
    assert np.abs(real).max() > 20.0
    monkeypatch.setattr(pp, "alpha_law", lambda phi, omega_p, alpha_max, beta:
                        np.zeros(np.shape(phi)))
    patched = assist_run(ctrl, pushes[150:])  # the same controller, mid-push
    assert np.all(patched == 0.0) and ctrl.record.alpha == 0.0
    fresh = make_controller("paper", CHAIR, DT)
    assert np.all(assist_run(fresh, pushes) == 0.0)


def test_alpha_law_and_regions_take_arrays_and_give_each_point_its_scalar_value():
    """Asserts that eq. 9 and the region classification over the whole (φ, ωp) grid as arrays
    equal, point by point (exactly), their values for scalar inputs (a numpy float, a str), NaN
    included, and that the regions come back as an array of "A"/"B"/"C" of the grid's shape."""
    phi, omega = np.meshgrid(np.append(PHIS, np.nan), np.append(OMEGAS, np.nan))
    alpha = alpha_law(phi, omega, 3.0, 3.0)
    regions = region(phi, omega, K)
    assert alpha.shape == phi.shape and regions.shape == phi.shape
    assert set(np.unique(regions)) == {"A", "B", "C"}
    for p, w, a, r in zip(phi.ravel(), omega.ravel(), alpha.ravel(), regions.ravel(),
                          strict=True):
        one = alpha_law(float(p), float(w), 3.0, 3.0)
        assert isinstance(one, np.floating) and one == a
        name = region(float(p), float(w), K)
        assert isinstance(name, str) and name == r
