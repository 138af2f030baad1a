"""Physics of the simulated chair against closed-form analysis (issue 2)."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from wheelchair_env.chair_config import ChairConfig
from wheelchair_env.env import WheelchairEnv
from wheelchair_env.physics import ChairPhysics
from wheelchair_env.terrain import make_terrain

G = 9.81


def _physics(angle_deg: float, config: ChairConfig | None = None) -> ChairPhysics:
    physics = ChairPhysics(config or ChairConfig(), make_terrain("ramp", angle_deg=angle_deg),
                           0.001)
    physics.place_at_start()
    return physics


def _tips_braked(angle_deg: float) -> bool:
    physics = _physics(angle_deg)
    physics.settle(0.05)
    physics.set_parking_brake(True)
    mujoco.mj_step(physics.model, physics.data, nstep=3000)
    return physics.frame_angles()[0] - math.radians(angle_deg) > 0.1


def test_static_rear_tipping_angle_braked_matches_centre_of_mass_within_one_degree():
    """Asserts that a braked chair facing uphill tips where the CoM passes over the contact line."""
    predicted = math.degrees(_physics(0.0).summary.static_stability_braked_rad)
    lo, hi = 5.0, 19.0
    assert not _tips_braked(lo) and _tips_braked(hi)
    for _ in range(7):  # bisection to (19 - 5) / 2**7 = 0.11°
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if _tips_braked(mid) else (mid, hi)
    assert abs(0.5 * (lo + hi) - predicted) < 1.0
    # The default chair lies in the published range of occupied manual chairs (issue 2).
    assert 10.0 <= predicted <= 30.0


@pytest.mark.parametrize("angle_deg", [3.0, 6.0, 10.0])
def test_unpowered_roll_down_matches_rolling_analysis(angle_deg: float):
    """Asserts that the free chair's speed after 1 s down a ramp matches the closed form.

    a = g·sinγ·m/(m + ΣI/r²) (drive and caster wheels), with the hinge drag B as viscous
    rolling resistance: v(t) = a·τ·(1 − e^(−t/τ)), τ = M_eff·R²/B. Tolerance 2%: tyre
    compression and the casters' soft contact (measured error here ≈ 0.3%).
    """
    physics = _physics(-angle_deg)  # facing downhill: rolls forward, casters trailing
    physics.settle()
    m, d, c = physics.model, physics.data, physics.summary
    caster_equiv = sum(
        m.body_inertia[m.body(n).id][1] / m.geom(g).size[0] ** 2
        for n, g in (("left_caster_wheel", "left_caster_wheel_collision"),
                     ("right_caster_wheel", "right_caster_wheel_collision"))
    )
    m_eff = c.total_mass_kg + c.wheel_inertia_kgm2 / c.wheel_radius_m**2 + caster_equiv
    accel = G * math.sin(math.radians(angle_deg)) * c.total_mass_kg / m_eff
    tau = m_eff * c.wheel_radius_m**2 / c.wheel_damping_nms
    mujoco.mj_step(m, d, nstep=1000)
    v = float(np.linalg.norm(d.qvel[physics.root_dof:physics.root_dof + 3]))
    assert v == pytest.approx(accel * tau * (1.0 - math.exp(-1.0 / tau)), rel=0.02)
    # Without rolling resistance the analysis would be off by more than the tolerance.
    assert abs(v - accel * 1.0) / (accel * 1.0) > 0.02


def test_push_torque_that_lifts_the_casters_matches_moment_balance():
    """Asserts that the casters lift at the push torque of the moment balance about the axle.

    On the body: τ_net + m·a·h = m·g·x at lift-off, with a = τ_net/(R·M_eff), τ_net = τ − B·ω
    (hinge drag reacts on the frame too). Tolerance 10% (issue 2): contact softness delays
    lift-off detection by a few ms of the torque ramp.
    """
    physics = ChairPhysics(ChairConfig(), make_terrain("flat"), 0.001)
    physics.place_at_start()
    physics.settle()
    m, d, c = physics.model, physics.data, physics.summary
    rate = 40.0  # N·m/s per wheel: slow against the pitch dynamics (k ≈ 6.7 1/s)
    while physics.casters_on_ground():
        torque = rate * d.time
        d.ctrl[2] = d.ctrl[3] = torque
        mujoco.mj_step(m, d)
        assert d.time < 3.0, "casters never lifted"
    omega = float(np.mean(d.qvel[physics.wheel_dof]))
    m_eff = c.total_mass_kg + c.wheel_inertia_kgm2 / c.wheel_radius_m**2
    moment = c.body_mass_kg * G * c.com_forward_m
    net = moment / (1.0 + c.body_mass_kg * c.com_height_m / (c.wheel_radius_m * m_eff))
    predicted = net + c.wheel_damping_nms * omega
    assert 2 * torque == pytest.approx(predicted, rel=0.10)
    # A strong push reaches it: under 40 N·m per hand (peak rim torques of strong starts).
    assert torque < 40.0


@pytest.mark.parametrize("angle_deg", [4.76, 6.0])
def test_accelerometer_reads_gravity_along_the_slope_at_rest(angle_deg: float):
    """Asserts that at rest on a slope γ the accelerometer reads g·sinγ along the frame's x.

    Exactly g·sin θp of the frame's true pitch (0.5%, the solver's residual), and g·sinγ within
    3%: the soft tyre contacts compress by a few tenths of a millimetre more under the casters
    than under the drive wheels, pitching the frame up to 0.15° nose-down against the slope.
    """
    env = WheelchairEnv(terrain="ramp", terrain_params={"angle_deg": angle_deg}, push="none",
                        sensors="ideal")
    env.reset(seed=0)
    env.set_parking_brake(True)
    for _ in range(200):
        obs, _, _, _, info = env.step(np.zeros(2))
    gamma = math.radians(angle_deg)
    assert obs["accelerometer"][0] == pytest.approx(G * math.sin(info["pitch_rad"]), rel=0.005)
    assert obs["accelerometer"][0] == pytest.approx(G * math.sin(gamma), rel=0.03)
    assert abs(info["pitch_rad"] - gamma) < math.radians(0.15)
    assert obs["accelerometer"][2] == pytest.approx(G * math.cos(gamma), rel=0.002)


def test_parked_chair_does_not_creep_on_the_steepest_preset():
    """Asserts that a braked chair on the steepest preset slope (course ramp, 6°) and on 10°
    moves less than 1 mm per minute (soft-contact creep bounded by impratio = 100)."""
    for angle in (6.0, 10.0):
        physics = _physics(angle)
        physics.settle()
        physics.set_parking_brake(True)
        mujoco.mj_step(physics.model, physics.data, nstep=2000)
        start = physics.axle_position().copy()
        mujoco.mj_step(physics.model, physics.data, nstep=10_000)
        moved = float(np.linalg.norm(physics.axle_position() - start))
        assert moved < 1e-3 * 10.0 / 60.0


def test_unbraked_chair_rolls_back_on_a_ramp():
    """Asserts that, brakes released, the chair on a 1:12 ramp rolls downhill (backwards)."""
    env = WheelchairEnv(terrain="ramp", push="none", sensors="ideal")
    env.reset(seed=0)
    for _ in range(1000):
        _, _, _, _, info = env.step(np.zeros(2))
    assert info["forward_speed_m_s"] < -0.3
    assert info["distance_m"] < -0.1


def test_encoder_moves_when_the_frame_pitches_with_the_wheel_still():
    """Asserts that the hub encoder reads θf + θp: pitching the frame over a still wheel moves it.

    A nose-up torque on the frame (xfrc_applied) tilts it about the axle (the chair also rolls
    a little); the encoder change equals the ground-referenced wheel rotation θf (integrated
    from the truth) plus the frame pitch change, not θf alone.
    """
    env = WheelchairEnv(push="none", sensors="ideal")
    obs0, info0 = env.reset(seed=0)
    frame = env.physics.frame_id
    env.data.xfrc_applied[frame, 4] = -140.0  # torque about −y: nose-up, N·m
    theta_f = 0.0
    for _ in range(300):
        obs, _, _, _, info = env.step(np.zeros(2))
        theta_f += float(np.mean(info["wheel_speed_rad_s"])) * env.control_dt
    d_pitch = info["pitch_rad"] - info0["pitch_rad"]
    d_enc = float(np.mean(obs["encoder"] - obs0["encoder"]))
    assert d_pitch > 0.05
    assert d_enc == pytest.approx(d_pitch + theta_f, abs=2e-3)  # 1 ms Euler sum of θf
    assert abs(d_enc - theta_f) > 0.9 * d_pitch
