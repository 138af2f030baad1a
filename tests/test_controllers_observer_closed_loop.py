"""The observer's claims (SPEC §3, paper Fig. 4-5) in WheelchairSlope-v0, ground truth from info.

Three runs of 12.5 s at 500 Hz (the claims are about the estimator, which is discretised exactly
at any period; 500 Hz halves the test time), each with the paper's gyro noise burst from
t = 10 s and a constant gyro bias of 0.005 rad/s, i.e. 1 σ of the default start-up residual
(``SensorConfig.gyro_initial_bias_std_rad_s``; drawn at random the seed-0 value is only 0.16 σ,
too small to show the drift the paper shows):

* level: flat ground, default push strokes, the full paper controller without the
  assisted-speed limit (its α = 3 strokes swing the speed by ≈ 3 rad/s each, which the lag
  measurement below needs; with the limit the swing is the rider's ≈ 0.8 rad/s, below the
  few-sample encoder filter's noise, and the measured lag is noise);
* wheelie: flat ground, a rider who lifts the casters with a hard push at 8 s and then holds
  the chair at its balance point (a PD law on the true pitch, as a rider balances by feel); the
  motors are off (observer only), so the rider alone balances;
* slope: the default 1:12 ramp, no push, the full paper controller (the chair creeps back).

A second observer with the paper's encoder equation (y_enc = θf) runs on the same stream. The
three runs are independent and are stepped as one batch; each chair gives, to the bit, what a
``WheelchairEnv`` of its own reset with seed 0 gives.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from gymnasium.utils import seeding

from controllers import make_controller
from controllers.assistance import ConstantRatio, PowerAssist
from controllers.composed import PaperController
from controllers.measurements import read_measurements
from controllers.observer import KalmanObserver, ObserverParams
from wheelchair_env.batch import ChairBatch, ChairSetup
from wheelchair_env.env import single_info
from wheelchair_env.faults import BiasStep, gyro_noise_burst
from wheelchair_env.sensors import SensorConfig

#: The tests share the module's runs: under pytest-xdist they run in one worker (one batch).
pytestmark = pytest.mark.xdist_group("observer_closed_loop")

HZ = 500.0
DURATION_S = 12.5
BURST_S = 10.0
#: 1 σ of the default start-up gyro bias, rad/s (ωp = −gyro[1], so −b on the y axis reads +b).
GYRO_BIAS_RAD_S = 0.005
SENSORS = SensorConfig(faults=(BiasStep("gyro", 0.0, -GYRO_BIAS_RAD_S, index=1),
                               gyro_noise_burst(start_s=BURST_S)))
LIFT_S = 8.0


class WheelieRider:
    """Lifts the casters with 2 × 40 N·m for 0.25 s at ``LIFT_S``, then balances the chair.

    Balance (per chair, N·m): τ = −300 (θp − θref) − 40 ωp with θref = 0.32 rad + 0.02 s·ωf
    (leaning back a little more when rolling faster brakes the chair); a forward push pitches
    the frame nose-up, so a pitch above the target asks for a backward push. Gains found by
    trial: the chair settles at its balance point (θp ≈ θtip ≈ 0.34 rad) rolling at ≈ 0.4 m/s.
    """

    def __init__(self) -> None:
        self.truth = (0.0, 0.0, 0.0)  # pitch (rad), pitch rate (rad/s), wheel speed (rad/s)

    def __call__(self, t: float, observation) -> tuple[float, float]:
        if t < LIFT_S:
            return 0.0, 0.0
        if t < LIFT_S + 0.25:
            return 40.0, 40.0
        pitch, rate, speed = self.truth
        tau = -300.0 * (pitch - 0.32 - 0.02 * speed) - 40.0 * rate
        tau = max(-60.0, min(60.0, tau))
        return 0.5 * tau, 0.5 * tau


KINDS = ("level", "wheelie", "slope")


def _runs() -> dict:
    """Each kind's run (module docstring), all three stepped in lockstep in one batch."""
    rider = WheelieRider()
    places = {"level": ("flat", "default"), "wheelie": ("flat", rider),
              "slope": ("ramp", "none")}
    batch = ChairBatch([ChairSetup(terrain=places[k][0], push=places[k][1], sensors=SENSORS)
                        for k in KINDS], control_hz=HZ)
    dt = batch.control_dt
    chairs = [ph.summary for ph in batch.physics]
    ctrls, paper_forms = [], []
    for kind, chair in zip(KINDS, chairs, strict=True):
        if kind == "wheelie":
            ctrl = PaperController(KalmanObserver(), PowerAssist(ConstantRatio(0.0)))
        else:
            ctrl = make_controller("paper", speed_limit=kind != "level")
        ctrl.reset(chair, dt)
        paper_form = KalmanObserver(ObserverParams(encoder_form="paper"))
        paper_form.reset(chair, dt)
        ctrls.append(ctrl)
        paper_forms.append(paper_form)
    batch_obs, batch_info = batch.reset(range(len(KINDS)), [seeding.np_random(0)[0]
                                                            for _ in KINDS])
    names = ("t", "pitch", "rate", "w", "enc", "gyro", "th", "wf", "df", "wf_paper", "casters")
    rows = {k: [] for k in KINDS}
    motors = [(0.0, 0.0)] * len(KINDS)
    action = np.zeros((len(KINDS), 2))
    for _ in range(round(DURATION_S * HZ)):
        for i, kind in enumerate(KINDS):
            obs = {k: v[i] for k, v in batch_obs.items()}
            info = single_info(batch_info, i)
            # the estimate from this observation belongs to the truth of the same instant
            torque = ctrls[i].act(obs)
            m = read_measurements(obs)
            motor = motors[i]
            paper_forms[i].step(m, m.push[0] + m.push[1] + motor[0] + motor[1], 0.0)
            motors[i] = tuple(torque.tolist())
            e = ctrls[i].observer
            rows[kind].append((info["time_s"], info["pitch_rad"], info["pitch_rate_rad_s"],
                               float(np.mean(info["wheel_speed_rad_s"])),
                               0.5 * (m.encoder[0] + m.encoder[1]), m.gyro_pitch_rate,
                               e.theta_p, e.omega_f, e.d_f, paper_forms[i].omega_f,
                               info["casters_on_ground"]))
            action[i] = torque / chairs[i].peak_motor_torque_nm
        batch_obs, _, term, _, batch_info = batch.step(action)
        w = KINDS.index("wheelie")
        rider.truth = (batch_info["pitch_rad"][w].item(),
                       batch_info["pitch_rate_rad_s"][w].item(),
                       float(np.mean(batch_info["wheel_speed_rad_s"][w])))
        for i, kind in enumerate(KINDS):
            assert not term[i], f"{kind}: episode ended at {batch_info['time_s'][i]:.2f} s"
    out = {}
    for kind, chair in zip(KINDS, chairs, strict=True):
        out[kind] = {k: np.array(v, dtype=float)
                     for k, v in zip(names, zip(*rows[kind], strict=True), strict=True)}
        out[kind]["chair"], out[kind]["dt"] = chair, dt
    return out


@pytest.fixture(scope="module")
def runs() -> dict:
    return _runs()


def _lag_samples(est: np.ndarray, truth: np.ndarray, max_lag: int = 50) -> int:
    """Delay of ``est`` behind ``truth``, samples: the peak of their cross-correlation.

    Taken as argmin over l of mean (est[k] − truth[k−l])², which for windows of equal energy
    is the argmax of Σ est[k]·truth[k−l] and, unlike the mean-removed correlation, is not
    pulled to the window edge by the slow trend of a speed signal.
    """
    costs = [np.mean((est[max_lag:] - truth[max_lag - lag:len(truth) - lag]) ** 2)
             for lag in range(max_lag)]
    return int(np.argmin(costs))


def _low_pass(x: np.ndarray, delay_samples: float) -> np.ndarray:
    """One-pole y[k] = a y[k−1] + (1−a) x[k] whose low-frequency group delay a/(1−a) samples
    equals ``delay_samples`` (= 1/(2π fc) in continuous time)."""
    a = delay_samples / (1.0 + delay_samples)
    y = np.empty_like(x)
    acc = x[0]
    for i, v in enumerate(x.tolist()):
        acc = a * acc + (1.0 - a) * v
        y[i] = acc
    return y


@pytest.mark.parametrize("kind", ["level", "wheelie", "slope"])
def test_pitch_estimate_stays_close_after_the_burst_where_the_integrated_gyro_drifts(runs, kind):
    """Asserts |θ̂p − θp| < 10 mrad after the 10 s burst while ∫gyro is 5× further off.

    10 mrad: the observer has no gyro-bias state, so a bias b leaves θ̂p off by about b times
    the accelerometer correction time (≈ 1 s: ≤ 5 mrad); in the wheelie the linear model's
    a_x ≈ g θp also reads sin θp as θp, θ − sin θ = 6.6 mrad at θtip (the two partly cancel
    there). The integrated gyro is off by b·t ≈ 0.06 rad by then. Measured (seed 0): observer
    6.1 / 4.7 / 5.7 mrad (level / wheelie / slope), integrated gyro 72 mrad in all three.
    """
    r = runs[kind]
    after = r["t"] >= BURST_S
    integrated = r["pitch"][0] + np.concatenate([[0.0], np.cumsum(r["gyro"][1:]) * r["dt"]])
    err_obs = np.max(np.abs(r["th"] - r["pitch"])[after])
    err_int = np.max(np.abs(integrated - r["pitch"])[after])
    assert err_obs < 0.010
    assert err_int > 5.0 * err_obs
    if kind == "wheelie":  # the claim is about a lifted chair: casters up the whole time
        assert not r["casters"][r["t"] >= LIFT_S + 0.5].any()
        assert np.mean(r["pitch"][after]) == pytest.approx(r["chair"].theta_tip_rad, abs=0.03)


def test_wheel_disturbance_is_large_on_a_slope_and_small_in_a_wheelie(runs):
    """Asserts mean d̂f ≈ −m g R sin γ (10 %) on the ramp and |mean d̂f| < 10 % of it in a wheelie.

    Both runs pitch the frame (the wheelie 4× more: a_x = g sin θp ≈ 3.3 against 0.8 m/s²), so
    an accelerometer alone would call the wheelie the steeper slope; the gyro tells the observer
    the pitch came from rotation. 10 %: rolling resistance and the creep's damping add ≈ 1 N·m
    to the gravity load. Measured: −26.0 N·m (gravity 24.8) and −1.4 N·m in the wheelie.
    """
    slope, wheelie = runs["slope"], runs["wheelie"]
    chair = slope["chair"]
    gravity = -chair.total_mass_kg * chair.gravity_m_s2 * chair.wheel_radius_m * math.sin(
        math.atan(1.0 / 12.0))
    d_slope = np.mean(slope["df"][slope["t"] >= BURST_S])
    d_wheelie = np.mean(wheelie["df"][wheelie["t"] >= BURST_S])
    assert d_slope == pytest.approx(gravity, rel=0.10)
    assert abs(d_wheelie) < 0.10 * abs(d_slope)


@pytest.mark.parametrize("kind", ["level", "wheelie", "slope"])
def test_speed_estimate_beats_the_filtered_encoder_difference_at_equal_lag(runs, kind):
    """Asserts RMS(ω̂f − ωf) < RMS(LPF(Δθenc/dt − gyro) − ωf) / 5, the LPF lagging ≥ the observer.

    The observer is linear time-invariant, so its lag is measured once, on the level run whose
    strokes make the speed vary (flat speeds in the wheelie and on the slope carry no timing);
    the low-pass cutoff is set so that its group delay 1/(2π fc) equals that lag (at least one
    sample). The finite difference subtracts the gyro: the encoder reads θf + θp. Factor 5: the
    1024-count encoder quantises 6.1 mrad, 3 rad/s per 2 ms sample, which a few-sample filter
    cannot smooth. Measured (lag 2 samples): observer 0.016 / 0.019 / 0.020 rad/s against
    0.32 / 0.21 / 0.33 rad/s.
    """
    level = runs["level"]
    sel = level["t"] >= 1.0
    lag = max(1, _lag_samples(level["wf"][sel], level["w"][sel]))
    r = runs[kind]
    sel = r["t"] >= 1.0
    fd = np.concatenate([[0.0], np.diff(r["enc"]) / r["dt"]]) - r["gyro"]
    lpf = _low_pass(fd, lag)
    if kind == "level":  # the filter's own measured lag is not smaller than the observer's
        assert _lag_samples(lpf[sel], r["w"][sel]) >= lag
    rms_obs = np.sqrt(np.mean((r["wf"] - r["w"])[sel] ** 2))
    rms_lpf = np.sqrt(np.mean((lpf - r["w"])[sel] ** 2))
    assert rms_obs < rms_lpf / 5.0


def test_paper_encoder_equation_reads_the_lift_as_wheel_speed(runs):
    """Asserts that with y_enc = θf the ω̂f error during the lift is ≈ +ωp (gain 0.8-1.05).

    The encoder turns by Δθp when the frame pitches; the paper's form takes that for wheel
    rotation. Regressing its ω̂f error on the true ωp over the lift (8-8.8 s, |ωp| up to
    1.6 rad/s) gives the cost: measured gain 0.95 (the accelerometer pulls back a little), RMS
    0.74 rad/s (0.23 m/s), against 0.02 rad/s for the relative (honest) form.
    """
    r = runs["wheelie"]
    lift = (r["t"] > LIFT_S) & (r["t"] < LIFT_S + 0.8)
    err_paper = (r["wf_paper"] - r["w"])[lift]
    err_honest = (r["wf"] - r["w"])[lift]
    wp = r["rate"][lift]
    assert np.max(np.abs(wp)) > 1.0  # a real lift
    gain = float(np.dot(err_paper, wp) / np.dot(wp, wp))
    assert 0.8 < gain < 1.05
    assert np.sqrt(np.mean(err_honest**2)) < 0.1 * np.sqrt(np.mean(err_paper**2))
