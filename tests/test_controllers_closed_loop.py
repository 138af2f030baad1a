"""Closed-loop tests of the paper's controllers in WheelchairSlope-v0 (SPEC §3-§6 claims).

The runs a claim compares (with and without a part, a grid of gains, both directions) are
independent and run as one batch (:func:`tests.closed_loop.run_batch`); each chair gives, to
the bit, what it gives alone in ``gym.make("WheelchairSlope-v0", ...)`` reset with seed 0.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from controllers import make_controller
from controllers.gravity import GravityParams
from controllers.lateral import LateralParams
from tests.closed_loop import Loop, Trace, run_batch
from wheelchair_env.batch import ChairSetup
from wheelchair_env.env import WheelchairEnv
from wheelchair_env.faults import gyro_noise_burst
from wheelchair_env.push import CallablePush, PushStrokes
from wheelchair_env.sensors import SensorConfig


def _loop(name, terrain="flat", terrain_params=None, push="none", sensors="default",
          seconds=None, **params) -> Loop:
    """One run of controller ``name`` with ``params`` in the env with these arguments, seed 0
    (push none by default)."""
    return Loop(name, params, ChairSetup(terrain=terrain, terrain_params=terrain_params,
                                         push=push, sensors=sensors), seconds=seconds)


def _tipped(trace: Trace) -> bool:
    """Whether the run ended by tipping over (its last step)."""
    return trace.terminated and bool(trace.info["tipped"][-1])


HARD_PUSH = PushStrokes.single(15.0, 0.3, 0.5)  # 15 N·m per wheel for 0.5 s, from 0.3 s


def test_alpha_law_survives_a_push_that_tips_the_conventional_unit():
    """Asserts the constant-α unit tips on a hard push and the α law (β = 3) does not."""
    conv, paper = run_batch([_loop("conventional", push=HARD_PUSH),
                             _loop("paper", push=HARD_PUSH, beta=3.0)], 2.0,
                            info=("tipped", "phi_rad"))
    assert _tipped(conv)
    assert not _tipped(paper)
    assert paper.info["phi_rad"].max() < -0.1  # a margin of > 0.1 rad to the balance


def test_weaker_beta_lets_the_pitch_come_closer_to_the_balance_point():
    """Asserts peak φ at β = 0.5 is closer to 0 than at β = 3 (paper's Fig. 11 ordering)."""
    peaks = {}
    betas = (0.5, 3.0)
    runs = run_batch([_loop("paper", push=HARD_PUSH, beta=b) for b in betas], 2.0,
                     info=("tipped", "phi_rad"))
    for beta, run in zip(betas, runs, strict=True):
        assert not _tipped(run), beta
        peaks[beta] = run.info["phi_rad"].max()
    assert peaks[0.5] > peaks[3.0] + 0.05


def test_gravity_compensation_creeps_at_d_over_b_plus_bd():
    """Asserts a parked-free chair on a 5° ramp, up (+5°) and down (−5°), creeps at d/(B+Bd)
    (10 %), torque ≈ −Bd/(B+Bd)·d.

    10 %: the real chair's damping and rolling losses differ from the summary's Bf by a
    fraction of an N·m·s/rad against B + Bd ≈ 41. Downhill (−5°) the same torque magnitude brakes.
    """
    angles = (5.0, -5.0)
    runs = run_batch([_loop("paper", terrain="ramp", terrain_params={"angle_deg": a})
                      for a in angles], 3.0,
                     info=("tipped", "wheel_speed_rad_s", "motor_torque_nm"), record=("d_f",))
    for angle_deg, run in zip(angles, runs, strict=True):
        chair = run.chair
        assert not _tipped(run), angle_deg
        bd = 40.0
        d = -chair.total_mass_kg * chair.gravity_m_s2 * chair.wheel_radius_m * math.sin(
            math.radians(angle_deg))
        b = chair.wheel_axis_damping_nms
        w = np.mean(run.info["wheel_speed_rad_s"][-500:].mean(axis=1))
        torque = np.mean(run.info["motor_torque_nm"][-1000:].sum(axis=1))
        assert w == pytest.approx(d / (b + bd), rel=0.10), angle_deg
        assert torque == pytest.approx(-bd / (b + bd) * d, rel=0.10), angle_deg
        # the observer separates the slope: d̂f ≈ d
        assert np.mean(run.record["d_f"][-500:]) == pytest.approx(d, rel=0.05), angle_deg


def test_without_compensation_the_chair_accelerates_down_the_ramp():
    """Asserts the bare chair is already 5× faster than the compensated creep after 3 s."""
    (run,) = run_batch([_loop("none", terrain="ramp", terrain_params={"angle_deg": 5.0})],
                       3.0, info=("wheel_speed_rad_s",))
    assert abs(np.mean(run.info["wheel_speed_rad_s"][-1])) > 5 * 0.64


def test_lateral_compensation_at_least_halves_the_heading_drift_on_a_5deg_cross_slope():
    """Asserts |heading| after 10 m on a 5° cross slope is at most half the uncompensated one.

    Symmetric default strokes, default paper controller (gravity compensation and the
    assisted-speed limit on), with and without the lateral compensator. Before the speed limit
    α_max = 3 drove the chair to > 5 m/s (10 m in 4.6 s, drift 0.027 rad) and the test ran at
    α_max = 0.5; with the limit the chair settles near 1.6 m/s (10 m in 6.7-7.0 s, inside the
    8 s run). Measured (seed 0): 0.105 without, 0.029 rad with. 0.03 rad: ten counts of the
    encoders' heading resolution (2R/W·2π/1024 ≈ 3.3 mrad), so the uncompensated drift is no
    quantisation artefact.
    """
    heads = {}
    laterals = (False, True)
    runs = run_batch([_loop("paper", terrain="cross_slope", terrain_params={"angle_deg": 5.0},
                            push="default", lateral=lateral) for lateral in laterals], 8.0,
                     info=("tipped", "distance_m", "heading_rad"))
    for lateral, run in zip(laterals, runs, strict=True):
        assert not _tipped(run), lateral
        at = int(np.argmax(run.info["distance_m"] >= 10.0))
        assert run.info["distance_m"][at] >= 10.0, lateral  # it did get to 10 m
        heads[lateral] = abs(run.info["heading_rad"][at])
    assert heads[False] > 0.03  # the drift is real
    assert heads[True] <= 0.5 * heads[False]


def test_observer_pitch_survives_the_gyro_burst_where_gyro_integration_drifts():
    """Asserts θ̂p stays within 5 mrad of the truth after the 10 s gyro burst, while the
    integrated gyro (bias 0.005 rad/s std at reset + walk) drifts at least twice as far.

    Measured (seed 0): observer 2.1 mrad, integrated gyro 9.0 mrad.
    """
    sensors = SensorConfig(faults=(gyro_noise_burst(),))
    (run,) = run_batch([_loop("paper", push="default", sensors=sensors)], 12.0,
                       info=("tipped", "time_s", "pitch_rad"), record=("theta_p",),
                       obs=("gyro",))
    assert not _tipped(run)
    t = run.info["time_s"]
    dt = t[1] - t[0]
    truth = run.info["pitch_rad"]
    est = run.record["theta_p"]
    gyro = -run.obs["gyro"][:, 1]
    integ = truth[0] + np.cumsum(gyro) * dt
    after = t >= 10.0
    err_obs = np.max(np.abs(est[after] - truth[after]))
    err_int = np.max(np.abs(integ[after] - truth[after]))
    assert err_obs < 0.005
    assert err_int > 2 * err_obs


#: The claims run at this rate are steady-state or slow (the 2-DOF loop's time constants are
#: 0.1-1.3 s), Hz.
FAST_HZ = 500.0


def _run_fast(loops, seconds=None, info=("wheel_speed_rad_s",)):
    """:func:`run_batch` at :data:`FAST_HZ`, each run checked to have gone its full length."""
    runs = run_batch(loops, seconds, control_hz=FAST_HZ, info=info)
    for lp, run in zip(loops, runs, strict=True):
        assert not run.terminated, lp.params
    return runs


def test_steady_motor_torque_on_the_ramp_grows_with_bd():
    """Asserts the no-push torque on the 1:12 ramp is Bd/(B+Bd)·|d| (10 %) for Bd 10, 20, 40,
    80, and the creep speed d/(B+Bd) (10 %).

    So it grows with Bd (the gravity the motors take over; checked where the predicted steps,
    4 % and 2 %, exceed the noise of the mean: 10 < 20 < 40). Each run lasts 6 closed-loop time
    constants (J+Jd)/(B+Bd) (1.3 s for Bd = 10, 0.7 s for Bd = 20), at least 3 s, and the
    mean is taken over the last of them (residue of the step response < 1 %); 10 % for the
    rolling losses the summary's Bf does not hold. Measured: 22.5, 23.7, 24.4, 24.4 N·m against
    22.8, 23.8, 24.3, 24.6; −2.30, −1.21, −0.63, −0.32 rad/s against −2.28, −1.19, −0.61,
    −0.31. (An earlier version stopped Bd = 10 after 3 s, 2.2 time constants, and read its
    unsettled 21 N·m as a shortfall.)
    """
    torques = []
    gains = (10.0, 20.0, 40.0, 80.0)
    probe = WheelchairEnv(terrain="ramp", push="none", control_hz=FAST_HZ).chair
    taus = [(probe.wheel_axis_inertia_kgm2 + GravityParams(damping_nms=bd).inertia_kgm2)
            / (probe.wheel_axis_damping_nms + bd) for bd in gains]
    runs = _run_fast([_loop("paper", terrain="ramp", seconds=max(6.0 * tau, 3.0),
                            lateral=False, damping_nms=bd) for bd, tau in zip(gains, taus,
                                                                              strict=True)],
                     info=("wheel_speed_rad_s", "motor_torque_nm"))
    for bd, tau, run in zip(gains, taus, runs, strict=True):
        n_last = round(tau * FAST_HZ)
        chair = run.chair
        d = chair.total_mass_kg * chair.gravity_m_s2 * chair.wheel_radius_m * math.sin(
            math.atan(1.0 / 12.0))
        b = chair.wheel_axis_damping_nms
        torque = np.mean(run.info["motor_torque_nm"][-n_last:].sum(axis=1))
        speed = np.mean(run.info["wheel_speed_rad_s"][-n_last:].mean(axis=1))
        assert torque == pytest.approx(bd / (b + bd) * d, rel=0.10), bd
        assert speed == pytest.approx(-d / (b + bd), rel=0.10), bd
        torques.append(torque)
    assert torques[0] < torques[1] < torques[2]


def test_derivative_filter_cuts_the_compensation_noise_but_not_its_mean_or_the_creep():
    """Asserts that on the 1:12 ramp with no push, Jd·s/(τs + 1) with τ = 10 ms cuts the
    standard deviation of the compensation torque at least 3× (measured 3.4 → 0.7 N·m) while
    its mean and the creep speed stay within 1 % of the unfiltered law's (a derivative filter
    leaves DC alone; 1 %: the two runs see different noise).

    Both at 1 kHz (the noise path is Jd/dt); statistics over 2-6 s, after the take-up
    ((J+Jd)/(B+Bd) ≈ 0.36 s).
    """
    stats = []
    taus = (0.0, 0.01)
    runs = run_batch([_loop("paper", terrain="ramp", lateral=False, derivative_filter_s=tau)
                      for tau in taus], 6.0, info=("tipped", "wheel_speed_rad_s"),
                     record=("torque_gravity",))
    for tau, run in zip(taus, runs, strict=True):
        assert not _tipped(run), tau
        torque = run.record["torque_gravity"][2000:].sum(axis=1)
        speed = np.mean(run.info["wheel_speed_rad_s"][2000:].mean(axis=1))
        stats.append((torque.mean(), torque.std(), speed))
    (m0, s0, v0), (m1, s1, v1) = stats
    assert s1 < s0 / 3.0
    assert m1 == pytest.approx(m0, rel=0.01)
    assert v1 == pytest.approx(v0, rel=0.01)


def test_gravity_compensator_leaves_the_push_response_on_level_ground_unchanged():
    """Asserts the wheel speed under default strokes differs by < 5 % of its peak with and
    without the compensator (Pn = P, eq. 10).

    Not 0: the real chair is not exactly Pn = 1/(Jf s + Bf) (rolling and caster losses, the
    pitch coupling of each stroke), and the compensator answers that mismatch as if it were a
    disturbance. A compensator that fed back speed without the nominal model would brake the
    push towards B/(B+Bd) ≈ 2 % of it. Eq. 10 is a property of the 2-DOF structure, so it is
    checked on the paper's parts side by side (no anti-tip gate, no monotone fade). Measured:
    0.29 rad/s against a 17.4 rad/s peak (1.7 %). With the defaults the gate cuts the forward
    compensation while α dips during each stroke: 0.88 rad/s against 13.3 (6.6 %), bounded at 8 %.
    """
    cases = (({"gate_compensators": False, "monotone_fade": False}, 0.05), ({}, 0.08))
    loops = []
    for params, _ in cases:
        lag = {k: v for k, v in params.items() if k == "monotone_fade"}
        loops += [_loop("paper", push="default", lateral=False, gravity=False, **lag),
                  _loop("paper", push="default", lateral=False, **params)]
    runs = _run_fast(loops, 4.0)
    for k, (params, tol) in enumerate(cases):
        without, with_ = runs[2 * k], runs[2 * k + 1]
        w0 = without.info["wheel_speed_rad_s"].mean(axis=1)
        w1 = with_.info["wheel_speed_rad_s"].mean(axis=1)
        assert np.max(np.abs(w1 - w0)) < tol * np.max(np.abs(w0)), params


def test_lateral_compensator_does_not_add_heading_drift_on_flat_ground():
    """Asserts max |heading| over 8 s of symmetric strokes on flat ground with the lateral
    compensator is at most 0.5 mrad above that without it.

    Flat ground has no heading disturbance: without the compensator the chair holds its
    heading within 0.05-0.12 mrad (seeds 0-2). Before the switch deadband of eq. 8's lag and
    the reference deadband of the compensator, rim noise leaked into the differential
    reference and the compensator *enforced* a drift of 0.7-24 mrad; 0.5 mrad separates the two.
    Measured (seed 0): 0.07 with, 0.06 mrad without.
    """
    heads = {}
    laterals = (False, True)
    runs = _run_fast([_loop("paper", push="default", lateral=lateral) for lateral in laterals],
                     8.0, info=("heading_rad",))
    for lateral, run in zip(laterals, runs, strict=True):
        heads[lateral] = np.abs(run.info["heading_rad"]).max()
    assert heads[True] <= heads[False] + 5e-4


def _limit_runs(loops, seconds, record=()):
    """Per loop (true forward speed m/s, summed motor torque N·m, the record fields) per step
    at 500 Hz, flat."""
    runs = run_batch(loops, seconds, control_hz=FAST_HZ,
                     info=("forward_speed_m_s", "motor_torque_nm"), record=record)
    out = []
    for lp, run in zip(loops, runs, strict=True):
        assert not run.terminated, (lp.controller, lp.params)
        out.append((run.info["forward_speed_m_s"], run.info["motor_torque_nm"].sum(axis=1),
                    run.record))
    return out


GENTLE_RIDER = PushStrokes(peak_torque_nm=6.0)  # alone: 0.9 m/s after 30 s


@pytest.mark.parametrize("name,params", [("paper", {}), ("conventional", {})])
def test_speed_limit_holds_an_assisted_chair_below_6_km_h(name, params):
    """Asserts that with α = 3 and 6 N·m strokes the chair settles between 1.2 and 1.8 m/s with
    the speed limit, and exceeds 3 m/s without it (both controllers).

    6 N·m (a gentle rider, who alone reaches 0.9 m/s in 30 s): the env's default 15 N·m strokes
    take the rider *alone* past 6 km/h (1.41 m/s at 8-10 s, 2.25 m/s at 25-30 s; the push model
    has no hand-speed limit), which no assistance limit can undo (see the next test). Window
    12-15 s: after the taper has settled (it holds from ≈ 5 s). 1.8 m/s: the taper ends at
    1.67, plus a stroke's speed swing. Measured: 1.61 m/s with (both), 5.8-5.9 without.
    """
    (v, _, rec), (v_free, _, _) = _limit_runs(
        [_loop(name, push=GENTLE_RIDER, **params),
         _loop(name, push=GENTLE_RIDER, speed_limit=False, **params)], 15.0,
        record=("speed_factor",))
    late = v[6000:]
    assert late.mean() > 1.2
    assert late.max() < 1.8
    assert rec["speed_factor"][6000:].min() < 1.0  # it is the limit that acts
    assert v_free[6000:].mean() > 3.0


def test_above_the_limit_the_motors_add_no_forward_torque():
    """Asserts that under the default 15 N·m strokes, wherever the true speed is ≥ 1.75 m/s the
    motor torque (both wheels, gravity and lateral compensation included) is ≤ 0.5 N·m, while
    the chair does pass 1.75 m/s (the rider's own strokes).

    Paper controller (α_max = 3) and conventional unit at α = 1.5 (at α = 3 the conventional
    unit tips over backwards on the first default stroke, at 1.0 s: no speed to limit). 1.75 m/s:
    the taper's end, 1.67 m/s, plus 0.08 m/s for the speed estimates' error (the encoder
    filter's lag during a stroke, ≈ 80 ms × 1 m/s²). 0.5 N·m: the compensators' answer to
    rim-noise-driven reference jitter. Without the speed factor on the compensators (assist
    tapered, compensation not) the gravity compensator gave up to 12.4 N·m here (the nominal
    model, ≈ 2.3 m/s on the rider's strokes alone, runs ahead of the chair). Measured with the
    cut: ≤ 0 N·m.
    """
    units = (("paper", {}), ("conventional", {"alpha": 1.5}))
    runs = _limit_runs([_loop(name, push="default", **params) for name, params in units], 10.0)
    for (name, _), (v, u, _) in zip(units, runs, strict=True):
        fast = v >= 1.75
        assert fast.sum() > 500, name  # at least 1 s above it
        assert u[fast].max() <= 0.5, name


def test_compensation_at_a_curb_stays_within_the_motor_limit():
    """Asserts that with the casters against the 5 cm step (``terrain="step"``, 30 N·m strokes)
    the gravity compensation the controller commands stays within ± peak motor torque per wheel,
    where without the anti-windup it winds up past 100 N·m (the nominal model accelerating
    while the chair is held).

    Measured (500 Hz, 5 s): ≤ 40 N·m with, 390 N·m without (1200 N·m after 8 s at 1 kHz).
    """
    worst, loops, raws = {}, [], {}
    settings = (True, False)
    for anti_windup in settings:
        ctrl = make_controller("paper", anti_windup=anti_windup)
        grav = ctrl.compensators[0]
        raw = raws[anti_windup] = []
        torque = grav.torque

        def spy(*args, torque=torque, raw=raw):
            out = torque(*args)  # (1, 2): the one chair's (left, right)
            raw.append(float(np.abs(out).max()))
            return out

        grav.torque = spy
        loops.append(Loop(ctrl, setup=ChairSetup(terrain="step", push=PushStrokes(
            peak_torque_nm=30.0))))
    runs = _run_fast(loops, 2500 / FAST_HZ, info=("distance_m",))
    peak = runs[0].chair.peak_motor_torque_nm
    for anti_windup, run in zip(settings, runs, strict=True):
        # held: casters at the step (1 m), axle at 0.52 m
        assert run.info["distance_m"][-1] < 0.6, anti_windup
        worst[anti_windup] = max(raws[anti_windup])
    assert worst[True] <= peak + 1e-9
    assert worst[False] > 100.0


def _spin_push(t, measured):
    """(15, −15) N·m until 1 s, then hands off: a rider spinning the chair on the spot."""
    return (15.0, -15.0) if t < 1.0 else (0.0, 0.0)


def _spin_runs():
    """Without and with the lateral compensator: the unwrapped heading, rad, at each step of
    :func:`_spin_push` (flat, 500 Hz), the times, the lateral compensator's left-wheel torque,
    N·m, and the chair."""
    loops = [Loop("paper", {"lateral": lateral}, ChairSetup(push=CallablePush(_spin_push)))
             for lateral in (False, True)]
    runs = run_batch(loops, 5.0, control_hz=FAST_HZ, info=("heading_rad", "time_s"),
                     record=("torque_lateral",))
    out = []
    for run in runs:
        assert not run.terminated
        heading, prev = 0.0, float(run.start["heading_rad"])
        hs = []
        for h in run.info["heading_rad"].tolist():
            heading += (h - prev + math.pi) % (2.0 * math.pi) - math.pi
            prev = h
            hs.append(heading)
        out.append((np.array(hs), run.info["time_s"], run.record["torque_lateral"][:, 0],
                    run.chair))
    return out


def test_lateral_compensator_does_not_go_on_turning_the_chair_after_the_rider_stops_steering():
    """Asserts that after a 1 s spin push (15, −15) N·m the chair with the lateral compensator
    stops turning: from 3 to 5 s its heading moves < 1° (measured 0.1°), its differential
    torque in the last second stays below half the motor limit (measured 9 of 40 N·m), and the
    turn after 1.5 s exceeds the bare chair's by at most the coast of the compensator's
    nominal model at the release turn rate, |ψ̇(1.5 s)|·(Jf/2)/(Bf/2 + 20), plus its
    back-calculated lead peak/KdΔ = 0.04 rad of wheel difference (2R/W·0.04 rad of heading).

    The earlier law, which integrated the rider's and the fading assist's steering whatever the
    motors delivered, went on turning the chair at ≈ 24°/s with its differential torque
    pinned at the motor limit (84° from 1.5 to 5 s). (A ratio to the bare chair's coast was
    tried as the bound; that coast ranges 1-8° with what the eq. 8 lag leaves over.)
    """
    (off, t, _, chair), (on, _, lat, _) = _spin_runs()
    at = {x: int(np.argmin(np.abs(t - x))) for x in (1.5, 3.0, 4.0, 5.0)}
    assert abs(on[at[5.0]] - on[at[3.0]]) < math.radians(1.0)
    assert np.max(np.abs(lat[at[4.0]:])) < 0.5 * chair.peak_motor_torque_nm
    rate = abs(on[at[1.5] + 1] - on[at[1.5] - 1]) / (t[at[1.5] + 1] - t[at[1.5] - 1])
    tau_nominal = (chair.wheel_axis_inertia_kgm2 / 2.0) / (chair.wheel_axis_damping_nms / 2.0
                                                          + LateralParams().nominal_damping_nms)
    lead = 2.0 * chair.wheel_radius_m / chair.track_width_m * (
        chair.peak_motor_torque_nm / LateralParams().stiffness_nm_rad)
    turn_on = abs(on[at[5.0]] - on[at[1.5]])
    turn_off = abs(off[at[5.0]] - off[at[1.5]])
    assert turn_on <= turn_off + rate * tau_nominal + lead


class _DiffEstimate:
    omega_diff = 0.0
    theta_diff = 0.0


def test_lateral_compensator_torque_and_nominal_lead_stay_within_the_motor_limit():
    """Asserts that with a blocked chair (static encoders) and a steering push (10, 0) N·m for
    2 s the lateral torque stays within ± peak motor torque, and that once the chair has moved
    by peak/KdΔ (+1 % for rounding of the coast) the compensator asks for no more turning.

    Without the clamp and back-calculation θnΔ ran to 2.5 rad and the torque to 2500 N·m.
    """
    from controllers.lateral import LateralCompensator
    from controllers.synthetic import synthetic_chair

    chair, dt = synthetic_chair(), 0.001
    lat = LateralCompensator()
    lat.reset(chair, dt)
    est = _DiffEstimate()
    peak, kd = chair.peak_motor_torque_nm, lat.params.stiffness_nm_rad
    worst = 0.0
    for k in range(4000):  # 2 s of push, then 2 s of nothing (the nominal model coasts)
        push = (10.0, 0.0) if k < 2000 else (0.0, 0.0)
        u, _ = lat.torque(est, np.array([push]), np.zeros((1, 2)))[0]
        worst = max(worst, abs(u))
    assert worst <= peak + 1e-9
    est.theta_diff = 1.01 * peak / kd
    u, _ = lat.torque(est, np.zeros((1, 2)), np.zeros((1, 2)))[0]
    assert u <= 0.0


def test_observer_pitch_is_right_from_the_first_step_on_a_ramp():
    """Asserts |θ̂p − θp| < 0.02 rad from the first step on the 1:12 ramp with no push (the
    observer's at-rest start is true: the env's first observation is of the parked chair; it
    read the brake-release transient and started 0.17 rad off, 0.07 at 0.5 s). 0.02 rad: one
    σ of the accelerometer noise over g plus the settled frame's 0.1° offset, with margin."""
    (run,) = run_batch([_loop("paper", terrain="ramp")], 1.0, info=("tipped", "pitch_rad"),
                       record=("theta_p",))
    assert not _tipped(run)
    err = run.record["theta_p"] - run.info["pitch_rad"]
    assert np.max(np.abs(err)) < 0.02
