"""Physics of the simulated chair against closed-form analysis."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from wheelchair_env import names
from wheelchair_env.chair_config import ChairConfig, RiderConfig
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


def _tipping_angle_from_the_centre_of_mass() -> float:
    """atan(x/z) of the whole chair's CoM (x ahead of the rear contact, z above the ground),
    deg, from MuJoCo's subtree CoM of the placed chair on level ground: independent of
    :mod:`wheelchair_env.summarize`. Braked, the chair is one rigid body that pivots about the
    rear contact line, which lies under the axle at any tilt of the ground."""
    physics = _physics(0.0)
    com = physics.data.subtree_com[physics.frame_id]
    axle = physics.axle_position()
    return math.degrees(math.atan2(com[0] - axle[0], com[2]))


def test_static_rear_tipping_angle_braked_matches_centre_of_mass():
    """Asserts that a braked chair facing uphill tips where its CoM passes over the rear
    contact line, within 0.3°: the bisection brackets it to 0.11°, and the soft tyre contacts
    sink by tenths of a millimetre (measured: tips between 10.8° and 10.9° for 10.96°).
    The chair summary's static stability equals the same geometry (1e-6 rad)."""
    predicted = _tipping_angle_from_the_centre_of_mass()
    summary = _physics(0.0).summary.static_stability_braked_rad
    assert summary == pytest.approx(math.radians(predicted), abs=1e-6)
    lo, hi = 5.0, 19.0
    assert not _tips_braked(lo) and _tips_braked(hi)
    for _ in range(7):  # bisection to (19 - 5) / 2**7 = 0.11°
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if _tips_braked(mid) else (mid, hi)
    assert abs(0.5 * (lo + hi) - predicted) < 0.3
    # The default chair lies in the published range of occupied manual chairs.
    assert 10.0 <= predicted <= 30.0


@pytest.mark.parametrize("angle_deg", [3.0, 6.0, 10.0])
def test_unpowered_roll_down_matches_rolling_analysis(angle_deg: float):
    """Asserts that the free chair's speed after 3 s down a ramp matches the closed form
    within 0.5 %.

    a = g·sinγ·m/(m + ΣI/r²) (drive and caster wheels), with every wheel's hinge drag as
    viscous rolling resistance, b = B/R² + ΣB_c/r_c² (N·s/m; the casters' is 7 % of the drive
    wheels'): v(t) = a·τ·(1 − e^(−t/τ)), τ = M_eff/b. 0.5 %: tyre compression and the casters'
    soft contact (measured 0.1 %). After 3 s the drag has taken ≈ 14 % off the speed, so
    a drag 30 % off would fail; so would leaving out the casters' (checked below).
    """
    physics = _physics(-angle_deg)  # facing downhill: rolls forward, casters trailing
    physics.settle()
    m, d, c = physics.model, physics.data, physics.summary
    casters = (("left_caster_wheel", "left_caster_wheel_collision", "left_caster_wheel_joint"),
               ("right_caster_wheel", "right_caster_wheel_collision",
                "right_caster_wheel_joint"))
    caster_mass = sum(m.body_inertia[m.body(n).id][1] / m.geom(g).size[0] ** 2
                      for n, g, _ in casters)
    caster_drag = sum(m.dof_damping[m.joint(j).dofadr[0]] / m.geom(g).size[0] ** 2
                      for _, g, j in casters)
    m_eff = c.total_mass_kg + c.wheel_inertia_kgm2 / c.wheel_radius_m**2 + caster_mass
    accel = G * math.sin(math.radians(angle_deg)) * c.total_mass_kg / m_eff

    def speed(drag_n_s_m: float, t: float) -> float:
        tau = m_eff / drag_n_s_m
        return accel * tau * (1.0 - math.exp(-t / tau))

    drag = c.wheel_damping_nms / c.wheel_radius_m**2 + caster_drag
    mujoco.mj_step(m, d, nstep=3000)
    v = float(np.linalg.norm(d.qvel[physics.root_dof:physics.root_dof + 3]))
    assert v == pytest.approx(speed(drag, 3.0), rel=0.005)
    # Each drag term is resolved: without the casters', or with the drive wheels' 30 % off,
    # the analysis would miss by more than the tolerance.
    assert abs(v - speed(drag - caster_drag, 3.0)) > 0.005 * v
    for scale in (0.7, 1.3):
        wrong = scale * c.wheel_damping_nms / c.wheel_radius_m**2 + caster_drag
        assert abs(v - speed(wrong, 3.0)) > 0.005 * v


def _caster_normal_force(physics: ChairPhysics) -> float:
    """Sum of the normal forces on both caster wheels, N (from the contacts' constraint
    forces; the contact sensors only say a contact exists, which outlives the load by ≈ 30 ms
    of soft-contact penetration)."""
    m, d = physics.model, physics.data
    caster_geoms = {m.geom(g).id for g in ("left_caster_wheel_collision",
                                            "right_caster_wheel_collision")}
    force = np.zeros(6)
    total = 0.0
    for i in range(d.ncon):
        con = d.contact[i]
        if con.geom1 in caster_geoms or con.geom2 in caster_geoms:
            mujoco.mj_contactForce(m, d, i, force)
            total += force[0]  # normal component, in the contact frame
    return total


def test_push_torque_that_lifts_the_casters_matches_moment_balance():
    """Asserts that the casters unload at the push torque of the moment balance about the
    axle, within 2 %.

    On the body: τ_net + m·a·h = m·g·x at lift-off, with a = τ_net/(R·M_eff), τ_net = τ − B·ω
    (hinge drag reacts on the frame too). Lift-off is read from the casters' normal force
    falling below 1 N (measured 0.45 % above the balance); 2 %: the 40 N·m/s per wheel ramp
    adds 0.13 % of the lift torque per millisecond the casters' soft contacts take to unload.
    """
    physics = ChairPhysics(ChairConfig(), make_terrain("flat"), 0.001)
    physics.place_at_start()
    physics.settle()
    m, d, c = physics.model, physics.data, physics.summary
    rate = 40.0  # N·m/s per wheel: slow against the pitch dynamics (k ≈ 6.7 1/s)
    mujoco.mj_forward(m, d)
    assert _caster_normal_force(physics) > 100.0  # parked, the casters carry ≈ 30 % of the weight
    while _caster_normal_force(physics) > 1.0:
        torque = rate * d.time
        d.ctrl[2] = d.ctrl[3] = torque
        mujoco.mj_step(m, d)
        assert d.time < 3.0, "casters never lifted"
    omega = float(np.mean(d.qvel[physics.wheel_dof]))
    m_eff = c.total_mass_kg + c.wheel_inertia_kgm2 / c.wheel_radius_m**2
    moment = c.body_mass_kg * G * c.com_forward_m
    net = moment / (1.0 + c.body_mass_kg * c.com_height_m / (c.wheel_radius_m * m_eff))
    predicted = net + c.wheel_damping_nms * omega
    assert 2 * torque == pytest.approx(predicted, rel=0.02)
    # A strong push reaches it: under 40 N·m per hand (peak rim torques of strong starts).
    assert torque < 40.0


@pytest.mark.parametrize("angle_deg", [4.76, 6.0])
def test_accelerometer_reads_gravity_along_the_slope_at_rest(angle_deg: float):
    """Asserts that at rest on a slope γ the accelerometer reads g·sinγ along the frame's x.

    Exactly g·sin θp of the frame's true pitch (0.5 %, the solver's residual), and g·sinγ
    within what the pitch offset allows: the soft tyre contacts compress by a few tenths of a
    millimetre more under the casters than under the drive wheels, pitching the frame up to
    0.15° nose-down against the slope (measured 0.10° at 4.76°, 0.08° at 6°), so
    |a_x − g·sinγ| ≤ g·cosγ·0.15° + the 0.5 % residual.
    """
    env = WheelchairEnv(terrain="ramp", terrain_params={"angle_deg": angle_deg}, push="none",
                        sensors="ideal")
    env.reset(seed=0)
    env.set_parking_brake(True)
    for _ in range(200):
        obs, _, _, _, info = env.step(np.zeros(2))
    gamma = math.radians(angle_deg)
    assert obs["accelerometer"][0] == pytest.approx(G * math.sin(info["pitch_rad"]), rel=0.005)
    offset = math.radians(0.15)
    assert abs(info["pitch_rad"] - gamma) < offset
    assert abs(obs["accelerometer"][0] - G * math.sin(gamma)) <= (
        G * math.cos(gamma) * offset + 0.005 * G * math.sin(gamma))
    assert obs["accelerometer"][2] == pytest.approx(G * math.cos(gamma), rel=0.002)


@pytest.mark.parametrize(("angle_deg", "rider_kg", "limit_mm_min"), [
    (6.0, 75.0, 1.0),   # the steepest preset (course ramp), facing uphill
    (10.0, 75.0, 1.0),  # default rider on 10°: measured 0.78 facing uphill
    (-10.0, 75.0, 1.0),  # facing downhill: 0.85
    (-10.0, 100.0, 1.2),  # the heaviest ISO dummy facing downhill, the worst case: 1.02
])
def test_parked_chair_creeps_less_than_a_millimetre_a_minute(angle_deg, rider_kg, limit_mm_min):
    """Asserts that a braked chair moves less than the limit per minute (MuJoCo's soft
    friction always slips at a steady rate, bounded by impratio = 100; with impratio 1 it is
    ≈ 80 mm/min). The default chair stays under 1 mm/min up to 10° either way; a 100 kg
    rider facing downhill on 10° just over it (limit 1.2 mm/min, measured 1.02)."""
    config = ChairConfig(rider=RiderConfig(mass_kg=rider_kg))
    physics = _physics(angle_deg, config)
    physics.settle()
    physics.set_parking_brake(True)
    mujoco.mj_step(physics.model, physics.data, nstep=2000)
    start = physics.axle_position()
    mujoco.mj_step(physics.model, physics.data, nstep=10_000)
    moved = float(np.linalg.norm(physics.axle_position() - start))
    assert moved < limit_mm_min * 1e-3 * 10.0 / 60.0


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
    a little); the encoder change equals the wheel's rotation in the world θf, integrated from
    the wheel bodies' own angular velocity (MuJoCo's, not the env's info), plus the frame pitch
    change, not θf alone. (With the drive-wheel axis flipped in the MJCF this fails.)
    """
    env = WheelchairEnv(push="none", sensors="ideal")
    obs0, info0 = env.reset(seed=0)
    m, d = env.model, env.data
    frame = env.physics.frame_id
    wheels = [m.body(b).id for b in names.DRIVE_WHEEL_BODIES]
    velocity = np.zeros(6)
    d.xfrc_applied[frame, 4] = -140.0  # torque about −y: nose-up, N·m
    theta_f = 0.0
    for _ in range(300):
        obs, _, _, _, info = env.step(np.zeros(2))
        spin = 0.0
        for body in wheels:  # world angular velocity about y: + rolling forward (+x)
            mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_BODY, body, velocity, 0)
            spin += 0.5 * velocity[1]
        theta_f += spin * env.control_dt
    d_pitch = info["pitch_rad"] - info0["pitch_rad"]
    d_enc = float(np.mean(obs["encoder"] - obs0["encoder"]))
    assert d_pitch > 0.05
    assert d_enc == pytest.approx(d_pitch + theta_f, abs=2e-3)  # 1 ms Euler sum of θf
    assert abs(d_enc - theta_f) > 0.9 * d_pitch
