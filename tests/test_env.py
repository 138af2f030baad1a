"""The Gymnasium env: API, determinism, bad input, rendering."""

from __future__ import annotations

import dataclasses
import math
import pickle
import warnings

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import wheelchair_env
from wheelchair_core.errors import ConfigError
from wheelchair_core.phase_plane import classify_region
from wheelchair_env.chair_config import RiderConfig
from wheelchair_env.env import WheelchairEnv
from wheelchair_env.faults import gyro_noise_burst
from wheelchair_env.push import PushModel
from wheelchair_env.sensors import SensorConfig
from wheelchair_env.terrain import PRESETS

INFO_KEYS = {
    "pitch_rad", "pitch_rate_rad_s", "phi_rad", "region", "roll_rad", "heading_rad",
    "wheel_speed_rad_s", "forward_speed_m_s", "distance_m", "lateral_deviation_m", "slope_rad",
    "casters_on_ground", "push_torque_nm", "motor_torque_nm", "tipped", "time_s",
}


@pytest.mark.parametrize("preset", PRESETS)
def test_check_env_passes_without_warnings_on_every_preset(preset):
    """Asserts that Gymnasium's env checker passes with no warning on each terrain preset."""
    env = WheelchairEnv(terrain=preset)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env, skip_render_check=True)


def test_make_with_defaults_registers_and_runs():
    """Asserts that gymnasium.make works with defaults and the spaces are as documented."""
    env = gym.make(wheelchair_env.ENV_ID)
    obs, info = env.reset(seed=1)
    assert set(obs) == {"encoder", "gyro", "accelerometer", "pushrim_torque"}
    assert {k: v.shape for k, v in obs.items()} == {
        "encoder": (2,), "gyro": (3,), "accelerometer": (3,), "pushrim_torque": (2,)}
    for space in env.observation_space.values():
        assert np.all(np.isfinite(space.low)) and np.all(np.isfinite(space.high))
    assert env.action_space.shape == (2,)
    assert np.all(env.action_space.low == -1) and np.all(env.action_space.high == 1)
    assert set(info) >= INFO_KEYS
    assert env.spec.max_episode_steps == 20_000


def _rollout(seed: int, steps: int, **kwargs):
    env = WheelchairEnv(**kwargs)
    obs, info = env.reset(seed=seed)
    out = [(obs, info)]
    rng = np.random.default_rng(123)
    for _ in range(steps):
        obs, _, terminated, _, info = env.step(rng.uniform(-0.3, 0.3, 2))
        out.append((obs, info))
        if terminated:
            break
    return out


def _same(a, b) -> bool:
    for (oa, ia), (ob, ib) in zip(a, b, strict=True):
        for k in oa:
            if oa[k].tobytes() != ob[k].tobytes():
                return False
        for k in ia:
            va, vb = np.asarray(ia[k]), np.asarray(ib[k])
            if va.tobytes() != vb.tobytes():
                return False
    return True


def test_same_seed_gives_bit_identical_ten_second_rollouts_with_all_noise_on():
    """Asserts that two 10 s rollouts with noise and a gyro fault are equal bit for bit."""
    sensors = SensorConfig(faults=(gyro_noise_burst(start_s=5.0),))
    a = _rollout(7, 10_000, sensors=sensors)
    b = _rollout(7, 10_000, sensors=sensors)
    assert len(a) == 10_001
    assert _same(a, b)


def test_different_seeds_give_different_observations():
    """Asserts that two seeds give different noisy observations."""
    a = _rollout(1, 50)
    b = _rollout(2, 50)
    assert not _same(a, b)


def test_reset_after_steps_equals_a_fresh_reset():
    """Asserts that reset(seed) after a run reproduces a fresh env's reset and next steps."""
    env = WheelchairEnv()
    env.reset(seed=3)
    for _ in range(500):
        env.step(np.array([0.5, 0.5]))
    again = [env.reset(seed=3)] + [env.step(np.zeros(2))[::4] for _ in range(100)]
    fresh_env = WheelchairEnv()
    fresh = [fresh_env.reset(seed=3)] + [fresh_env.step(np.zeros(2))[::4] for _ in range(100)]
    assert _same(again, fresh)


def test_env_pickles_and_continues_identically():
    """Asserts that a pickled env resumes with exactly the same observations."""
    env = WheelchairEnv()
    env.reset(seed=5)
    for _ in range(100):
        env.step(np.full(2, 0.2))
    clone = pickle.loads(pickle.dumps(env))
    a = [env.step(np.full(2, 0.2))[::4] for _ in range(100)]
    b = [clone.step(np.full(2, 0.2))[::4] for _ in range(100)]
    assert _same(a, b)


@pytest.mark.parametrize("action", [np.zeros(3), np.zeros((2, 1)), np.zeros(1)])
def test_wrong_action_shape_raises_value_error(action):
    """Asserts that an action of the wrong shape raises ValueError."""
    env = WheelchairEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="shape"):
        env.step(action)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_action_raises_and_leaves_physics_unchanged(bad):
    """Asserts that a NaN/inf action raises ValueError and does not advance or change the state."""
    env = WheelchairEnv()
    env.reset(seed=0)
    env.step(np.zeros(2))
    before = (env.data.time, env.data.qpos.copy(), env.data.qvel.copy())
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array([0.0, bad]))
    assert env.data.time == before[0]
    assert np.array_equal(env.data.qpos, before[1]) and np.array_equal(env.data.qvel, before[2])


def test_out_of_range_action_is_clipped_and_reported():
    """Asserts that an action beyond ±1 is clipped and info reports the applied torque."""
    env = WheelchairEnv(push="none")
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.array([3.0, -2.0]))
    peak = env.chair.peak_motor_torque_nm
    assert np.allclose(info["motor_torque_nm"], [peak, -peak])


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"terrain": "moon"}, "terrain = .moon.*flat"),
        ({"terrain": "ramp", "terrain_params": {"angle_deg": 14.0}}, "terrain slope"),
        ({"rider": {"mass_kg": -3.0}}, r"rider\.mass_kg"),
        ({"rider": {"com_forward_m": -0.1}}, r"rider\.com_forward_m"),
        ({"rider": {"height": 1.0}}, r"rider\.height"),
        ({"sensors": "perfect"}, "sensors"),
        ({"control_hz": 10.0}, "control_hz"),
        ({"push": "shove"}, "push"),
        # a curb 0.3 m ahead of the drive wheels is under the casters (they reach 0.49 m)
        ({"terrain": "step", "terrain_params": {"approach_m": 0.3}}, "approach_m.*0.490"),
    ],
)
def test_invalid_configuration_raises_error_naming_the_field(kwargs, field):
    """Asserts that each invalid setting raises ConfigError naming the field and the range."""
    with pytest.raises(ConfigError, match=field):
        WheelchairEnv(**kwargs)


def test_zero_encoder_resolution_raises_error_naming_the_field():
    """Asserts that an encoder with 0 counts per revolution is refused, naming the field."""
    with pytest.raises(ConfigError, match="encoder_counts_per_rev"):
        WheelchairEnv(sensors=SensorConfig(encoder_counts_per_rev=0))


def test_physics_warning_ends_the_episode_with_its_name(tmp_path, monkeypatch):
    """Asserts that a MuJoCo warning terminates the episode and is named in info."""
    monkeypatch.chdir(tmp_path)  # MuJoCo logs warnings to MUJOCO_LOG.TXT in the cwd
    env = WheelchairEnv(push="none")
    env.reset(seed=0)
    env.data.qvel[0] = 1e12  # a blow-up: MuJoCo warns (bad qacc/qvel) and resets the state
    _, _, terminated, _, info = env.step(np.zeros(2))
    assert terminated
    assert "BAD" in info["physics_error"]


def test_tipping_over_terminates_with_penalty():
    """Asserts that a hard constant push with full motor torque tips the chair and ends it."""
    env = WheelchairEnv(push="none", sensors="ideal")
    env.reset(seed=0)
    for _ in range(5000):
        _, _, terminated, _, info = env.step(np.ones(2))
        if terminated:
            break
    assert terminated and info["tipped"]
    assert info["reward_tip"] == -env.reward_config.tip_penalty
    assert info["phi_rad"] > 0.0


def test_reward_is_the_sum_of_its_terms():
    """Asserts that the reward equals the sum of the info reward_* terms at every step."""
    env = WheelchairEnv()
    env.reset(seed=0)
    for _ in range(1500):
        _, reward, _, _, info = env.step(np.full(2, 0.2))
        terms = [v for k, v in info.items() if k.startswith("reward_")]
        assert reward == pytest.approx(sum(terms), abs=1e-12)


def test_pushrim_sensor_reads_the_applied_push():
    """Asserts that the ideal push-rim sensor equals the push torque applied by the rider."""
    env = WheelchairEnv(sensors="ideal")
    env.reset(seed=0)
    seen = 0.0
    for _ in range(1000):
        obs, _, _, _, info = env.step(np.zeros(2))
        assert np.array_equal(obs["pushrim_torque"], info["push_torque_nm"])
        seen = max(seen, float(info["push_torque_nm"][0]))
    assert seen > 10.0


def test_rgb_array_rendering_gives_an_image():
    """Asserts that rgb_array rendering returns a non-blank (height, width, 3) uint8 image."""
    env = WheelchairEnv(render_mode="rgb_array", width=160, height=120)
    env.reset(seed=0)
    try:
        image = env.render()
    except Exception as exc:  # no OpenGL backend on this machine (e.g. no libEGL)
        pytest.skip(f"offscreen OpenGL unavailable: {exc}")
    assert image.shape == (120, 160, 3) and image.dtype == np.uint8
    assert image.std() > 5.0
    env.close()


def test_anti_tip_bars_stop_the_fall_that_tips_the_plain_chair():
    """Asserts that with anti-tip bars the full-torque run that tips the plain chair does not."""
    from wheelchair_env.chair_config import ChairConfig

    env = WheelchairEnv(push="none", sensors="ideal", chair=ChairConfig(anti_tip=True))
    env.reset(seed=0)
    peak_pitch = 0.0
    for _ in range(3000):
        _, _, terminated, _, info = env.step(np.ones(2))
        peak_pitch = max(peak_pitch, info["pitch_rad"])
        assert not terminated
    assert 0.05 < peak_pitch < env.chair.theta_tip_rad  # bars touched, CoM never over the axle


def _braked_rear_share(angle_deg: float) -> float:
    """Share of the chair's weight component normal to a γ slope that the braked drive wheels
    carry, parked facing uphill (from their contacts' normal forces; the casters roll freely,
    so only this share can hold the chair by friction)."""
    env = WheelchairEnv(terrain="ramp", terrain_params={"angle_deg": angle_deg}, push="none",
                        sensors="ideal")
    env.reset(seed=0)
    env.set_parking_brake(True)
    for _ in range(300):
        env.step(np.zeros(2))
    m, d = env.model, env.data
    wheels = {m.geom(g).id for g in wheelchair_env.names.DRIVE_WHEEL_GEOMS}
    force, rear = np.zeros(6), 0.0
    for i in range(d.ncon):
        if d.contact[i].geom1 in wheels or d.contact[i].geom2 in wheels:
            mujoco.mj_contactForce(m, d, i, force)
            rear += force[0]
    weight = env.chair.total_mass_kg * env.chair.gravity_m_s2
    return rear / (weight * math.cos(math.radians(angle_deg)))


@pytest.mark.parametrize(("scale", "slides"), [(0.9, True), (1.1, False)])
def test_braked_chair_slides_only_where_ground_friction_is_below_the_coulomb_limit(scale,
                                                                                   slides):
    """Asserts that a braked chair on 6° slides iff μ < μ* = tanγ / (share of the normal load
    on the braked drive wheels) (Coulomb friction on the braked wheels only: the casters
    roll). μ* ≈ 0.123 here, not tan 6° = 0.105: tested at 0.9·μ* and 1.1·μ*."""
    share = _braked_rear_share(6.0)
    assert 0.7 < share < 1.0
    mu_star = math.tan(math.radians(6.0)) / share
    env = WheelchairEnv(terrain="ramp",
                        terrain_params={"angle_deg": 6.0, "friction": scale * mu_star},
                        push="none", sensors="ideal")
    _, start = env.reset(seed=0)
    env.set_parking_brake(True)
    for _ in range(1000):
        _, _, _, _, info = env.step(np.zeros(2))
    # 1 s: sliding at 0.9·μ* covers ≈ 0.1 m, holding creeps < 0.1 mm
    assert (info["distance_m"] - start["distance_m"] < -0.01) == slides


def test_info_truth_equals_the_physics_terrain_and_phase_plane_helpers():
    """Asserts that the step's inlined truth (angles, contacts, slope, distance, region) equals
    ChairPhysics, Terrain and classify_region bit for bit on a course with ramps and a step."""
    env = WheelchairEnv(terrain="course", sensors="ideal")
    env.reset(seed=1)
    ph, terrain = env.unwrapped.physics, env.unwrapped.terrain
    rng = np.random.default_rng(2)
    for k in range(3000):
        _, _, terminated, _, info = env.step(rng.uniform(-0.2, 1.0, 2) if k % 50 else np.ones(2))
        assert (info["pitch_rad"], info["roll_rad"], info["heading_rad"]) == ph.frame_angles()
        assert info["pitch_rate_rad_s"] == ph.pitch_rate()
        assert info["casters_on_ground"] is ph.casters_on_ground()
        x = float(ph.axle_position()[0])
        assert info["slope_rad"] == terrain.slope(x)
        assert info["distance_m"] == terrain.distance_along(x)
        assert info["region"] == classify_region(info["phi_rad"], info["pitch_rate_rad_s"],
                                                 env.chair.k_rad_s)
        assert type(info["tipped"]) is bool and not info["tipped"] and not terminated
    assert info["distance_m"] > 1.0  # it did cross pieces of the course


def test_unpickled_env_drives_and_watches_its_own_data():
    """Asserts that after unpickling the env writes its controls into, and reads warnings from,
    its own (copied) MjData, not the original's."""
    env = WheelchairEnv(push="none")
    env.reset(seed=0)
    clone = pickle.loads(pickle.dumps(env))
    clone.step(np.array([0.7, -0.3]))
    assert clone.data.ctrl[:2].tolist() == [0.7, -0.3]
    assert env.data.ctrl[:2].tolist() == [0.0, 0.0]
    clone.data.warning.number[int(mujoco.mjtWarning.mjWARN_BADQACC)] = 1
    assert "physics_error" not in env.step(np.zeros(2))[4]
    _, _, terminated, _, info = clone.step(np.zeros(2))
    assert terminated and "BADQACC" in info["physics_error"]


def test_set_rider_then_reset_runs_as_an_env_built_with_that_rider():
    """Asserts that set_rider (in place, no recompile) gives the summary, the model arrays and
    then, after reset, the observations of an env compiled with that rider, bit for bit."""
    rider = RiderConfig(mass_kg=95.0, com_forward_m=0.10, com_height_m=0.50)
    env = WheelchairEnv(terrain="ramp")
    env.set_rider(rider)
    fresh = WheelchairEnv(terrain="ramp", rider=rider)
    assert env.chair == fresh.chair and env.chair_config == fresh.chair_config
    for name in ("body_mass", "body_pos", "body_inertia", "body_subtreemass", "dof_M0"):
        np.testing.assert_array_equal(getattr(env.model, name), getattr(fresh.model, name))
    runs = []
    for e in (env, fresh):
        obs, _ = e.reset(seed=3)
        seq = [obs["accelerometer"].copy()]
        for _ in range(300):
            obs, *_ = e.step(np.array([0.2, 0.2]))
            seq.append(np.concatenate(list(obs.values())))
        runs.append(seq[1:])
    np.testing.assert_array_equal(runs[0], runs[1])


def test_set_rider_refuses_a_rider_the_terrain_cannot_hold_and_changes_nothing():
    """Asserts that a rider whose chair would tip parked on the env's ramp, or could not stand
    at all, is refused with a ConfigError, and that the env keeps its old rider, summary and
    state: mid-episode, the run goes on exactly as a twin's that never tried."""
    env = WheelchairEnv(terrain="ramp", terrain_params={"angle_deg": 8.0})
    twin = WheelchairEnv(terrain="ramp", terrain_params={"angle_deg": 8.0})
    for e in (env, twin):
        e.reset(seed=0, options={"initial_speed_m_s": 1.0})
        for _ in range(100):
            e.step(np.array([0.2, 0.2]))
    before = (env.chair, env.chair_config, env.model.body_mass.copy(), env.data.qpos.copy())
    with pytest.raises(ConfigError, match="terrain slope"):
        env.set_rider({"com_forward_m": 0.0, "com_height_m": 0.7})  # braked stability ≈ 1°
    with pytest.raises(ConfigError, match="rider"):
        env.set_rider({"com_forward_m": -0.2})  # CoM behind the axle: cannot stand at all
    assert (env.chair, env.chair_config) == before[:2]
    np.testing.assert_array_equal(env.model.body_mass, before[2])
    np.testing.assert_array_equal(env.data.qpos, before[3])  # the state too
    for _ in range(100):  # and the run goes on as if nothing was tried
        o1, *_ = env.step(np.array([0.2, 0.2]))
        o2, *_ = twin.step(np.array([0.2, 0.2]))
    np.testing.assert_array_equal(o1["encoder"], o2["encoder"])
    with pytest.raises(ConfigError, match="rider"):
        env.set_rider("heavy")


def test_a_float32_action_steps_exactly_as_the_same_float64_action():
    """Asserts that float32 actions (the action space's dtype, taken without a copy) give the
    same run, bit for bit, as their float64 values, and are still shape-checked."""
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1.2, 1.2, size=(200, 2)).astype(np.float32)
    runs = []
    for dtype in (np.float32, np.float64):
        env = WheelchairEnv(terrain="ramp")
        env.reset(seed=5)
        runs.append([np.concatenate([*env.step(a.astype(dtype))[0].values()])
                     for a in actions])
    np.testing.assert_array_equal(runs[0], runs[1])
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(3, dtype=np.float32))


def test_reset_options_start_the_chair_rolling_at_the_given_speed_and_heading():
    """Asserts that reset(options=...) gives info speed and heading equal to the options (the
    chair is released rolling, so on flat ground they read back to round-off, 1e-9), that the
    chair keeps rolling, and that no options mean a start at rest."""
    env = WheelchairEnv(terrain="flat", push="none", sensors="ideal")
    _, info = env.reset(seed=0, options={"initial_speed_m_s": 0.8, "initial_heading_rad": 0.1})
    assert info["forward_speed_m_s"] == pytest.approx(0.8, abs=1e-9)
    assert info["heading_rad"] == pytest.approx(0.1, abs=1e-6)  # settled yaw creep ≈ 1e-7
    assert np.mean(info["wheel_speed_rad_s"]) == pytest.approx(0.8 / env.chair.wheel_radius_m,
                                                               rel=1e-6)
    for _ in range(200):
        _, _, _, _, info = env.step(np.zeros(2))
    assert info["forward_speed_m_s"] > 0.7  # 0.2 s of rolling drag loses a few per cent
    _, info = env.reset(seed=0)
    assert abs(info["forward_speed_m_s"]) < 1e-3


@pytest.mark.parametrize("options, field", [
    ({"initial_speed_m_s": 5.0}, "options.initial_speed_m_s"),
    ({"initial_heading_rad": 2.0}, "options.initial_heading_rad"),
    ({"rider": None}, "options.rider"),
    ({"initial_speed_m_s": "fast"}, "options.initial_speed_m_s"),
    ({"initial_speed_m_s": True}, "options.initial_speed_m_s"),
    ({"initial_heading_rad": None}, "options.initial_heading_rad"),
    (5, "options = 5"),  # these raised TypeError / ValueError naming nothing
    ("abc", "options = 'abc'"),
    ({1: 0.2, "bogus": 1}, "options.1"),
])
def test_bad_reset_options_raise_config_error_naming_the_key(options, field):
    """Asserts that an unknown or out-of-range reset option, or options that are not a dict,
    are refused, naming them, before the generator is seeded (it was seeded first)."""
    env = WheelchairEnv()
    env.reset(seed=1)
    state = env.np_random.bit_generator.state
    with pytest.raises(ConfigError, match=field):
        env.reset(seed=5, options=options)
    assert env.np_random_seed == 1 and env.np_random.bit_generator.state == state


def test_observation_and_info_describe_the_state_after_the_step():
    """Asserts that after each step the ideal encoder, gyro and frame angles equal those of a
    fresh ``mj_forward`` of the env's current qpos/qvel (to the bit), on a rolling start: the
    reading is not the state one physics step back, and the first step already moves."""
    env = WheelchairEnv(terrain="ramp", sensors="ideal", push="none")
    obs0, _ = env.reset(seed=0, options={"initial_speed_m_s": 1.0})
    probe = mujoco.MjData(env.model)
    gyro, enc = env.physics.gyro, env.physics.encoder
    for k in range(50):
        obs, _, _, _, info = env.step(np.array([0.3, -0.2]))
        probe.qpos[:], probe.qvel[:] = env.data.qpos, env.data.qvel
        mujoco.mj_forward(env.model, probe)
        np.testing.assert_array_equal(obs["encoder"], probe.sensordata[enc])
        np.testing.assert_array_equal(obs["gyro"], probe.sensordata[gyro])
        r = probe.xmat[env.physics.frame_id]
        assert info["pitch_rad"] == np.arctan2(r[6], np.hypot(r[0], r[3]))
        if k == 0:
            assert np.all(obs["encoder"] > obs0["encoder"] + 1e-3)  # 1 m/s for 1 ms: 3 mrad


def test_the_split_step_follows_bare_mj_step_bit_for_bit():
    """Asserts the env's trajectory (qpos, qvel) over 2 s of random actions equals bare
    ``mj_step`` from the same state with the same controls, exactly."""
    env = WheelchairEnv(terrain="course")
    env.reset(seed=3)
    bare = mujoco.MjData(env.model)
    mujoco.mj_copyData(bare, env.model, env.data)
    rng = np.random.default_rng(0)
    for _ in range(2000):
        env.step(rng.uniform(-1.0, 1.0, 2))
        bare.ctrl[:] = env.data.ctrl
        mujoco.mj_step(env.model, bare)
    np.testing.assert_array_equal(env.data.qpos, bare.qpos)
    np.testing.assert_array_equal(env.data.qvel, bare.qvel)


def test_the_clock_is_steps_times_the_control_period_and_faults_start_on_time():
    """Asserts time_s is exactly k/control_hz after k steps (MuJoCo's summed clock reads
    9.999999999999897 after 10 000 steps of 1 ms) and that a gyro burst from 10 s is in the
    observation stamped 10 s, not one step later."""
    burst = (gyro_noise_burst(start_s=10.0, std_rad_s=1.0),)
    env = WheelchairEnv(push="none", sensors=dataclasses.replace(SensorConfig.ideal(),
                                                                 faults=burst))
    env.reset(seed=0)
    a = np.zeros(2)
    for k in range(1, 10001):
        obs, _, _, _, info = env.step(a)
        if k in (1, 3, 9999):
            assert info["time_s"] == k / 1000.0
            assert abs(obs["gyro"]).max() < 1e-3  # before the burst: the ideal gyro at rest
    assert info["time_s"] == 10.0 and env.data.time == 10.0
    assert abs(obs["gyro"]).max() > 1e-2  # the burst (σ = 1 rad/s) is on at 10 s


def test_bad_set_rider_and_parking_brake_arguments_raise_config_error_naming_them():
    """Asserts an unknown rider field and a non-bool brake setting are refused by name."""
    env = WheelchairEnv()
    with pytest.raises(ConfigError, match=r"rider\.mass"):
        env.set_rider({"mass": 80.0})
    with pytest.raises(ConfigError, match="on"):
        env.set_parking_brake("no")


class _NanRider(PushModel):
    """A user push model that breaks down after 5 ms."""

    def __call__(self, t, measured):
        return np.array([math.nan if t > 0.005 else 1.0, 0.0])


@pytest.mark.parametrize("push", [_NanRider(), lambda t, obs: (math.nan, 0.0)])
def test_a_push_giving_nan_raises_before_the_physics_moves(push):
    """Asserts a push model (subclass or callable) returning NaN raises ValueError naming it
    and leaves the state as it was (a subclass's NaN used to end the episode as a MuJoCo
    bad-ctrl warning)."""
    env = WheelchairEnv(push=push)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"push (model|function)"):
        for _ in range(10):
            qpos = env.data.qpos.copy()
            env.step(np.zeros(2))
    np.testing.assert_array_equal(env.data.qpos, qpos)


def test_leaving_the_built_terrain_truncates_with_finite_reward():
    """Asserts that rolling back past the 10 m the terrain extends behind the start truncates
    the episode with info["off_terrain"], a finite reward and distance, NaN slope; before the
    edge neither flag nor truncation."""
    env = WheelchairEnv(terrain="step", sensors="ideal", push="none")
    env.reset(seed=0, options={"initial_speed_m_s": -3.0})
    for _ in range(6000):
        _, reward, _, truncated, info = env.step(np.array([-0.08, -0.08]))
        x = float(env.physics.axle_position()[0])
        if x > -9.9:
            assert not truncated and "off_terrain" not in info
        if truncated:
            break
    assert truncated and info["off_terrain"] and x < -10.0
    assert math.isfinite(reward) and math.isfinite(info["distance_m"])
    assert math.isnan(info["slope_rad"])


@pytest.mark.parametrize("terrain, params, heading", [
    ("ramp", {"angle_deg": 10.0}, 1.5),  # across a steep ramp
    ("cross_slope", {"angle_deg": 8.0}, 0.0),  # along a cross slope
    ("ramp", {}, 1.0),
    ("flat", {}, 0.7),
])
def test_forward_speed_is_the_speed_along_the_rolling_direction_on_any_surface(
        terrain, params, heading):
    """Asserts forward_speed_m_s equals the axle's 3-D speed (1e-6 m/s) for a rolling start
    at any heading on ramps and cross slopes, driving forwards, and its negative backwards
    (a horizontal projection divided by the along-path slope's cosine was 1.5 % off across a
    10° ramp and 1 % along an 8° cross slope)."""
    for v in (2.0, -1.0):
        env = WheelchairEnv(terrain=terrain, terrain_params=params, sensors="ideal",
                            push="none")
        _, info = env.reset(seed=0, options={"initial_speed_m_s": v,
                                             "initial_heading_rad": heading})
        speed = float(np.linalg.norm(env.data.qvel[env.physics.root_dof:][:3]))
        assert info["forward_speed_m_s"] == pytest.approx(math.copysign(speed, v), abs=1e-6)


@pytest.mark.parametrize("hz", [1000.0, 500.0])
def test_render_fps_is_the_step_rate(hz):
    """Asserts metadata["render_fps"] equals the control rate (one frame per step), so
    RecordVideo and HumanRendering play in real time (it was 50 at 1 kHz: 20× slow)."""
    env = WheelchairEnv(control_hz=hz)
    assert env.metadata["render_fps"] == round(hz) == round(1.0 / env.control_dt)
    assert WheelchairEnv.metadata["render_fps"] == 1000  # the class default is not changed


def test_reset_observes_the_parked_chair_then_releases_the_brakes():
    """Asserts that on a 1:12 ramp the reset observation is that of the chair parked at rest
    (ideal accelerometer = g·sin θp within 5 %: after the 0.3 s settle the braked chair still
    sinks into its soft contacts, measured 2.6 %; the release transient read −0.95 m/s² for
    +0.80) and that the brakes are off afterwards, so the chair rolls back from step 1; a
    rolling start is released before it is set rolling."""
    env = WheelchairEnv(terrain="ramp", sensors="ideal", push="none")
    obs, info = env.reset(seed=0)
    g = env.chair.gravity_m_s2
    assert obs["accelerometer"][0] == pytest.approx(g * math.sin(info["pitch_rad"]), rel=0.05)
    assert not env.data.eq_active.any()
    for _ in range(200):
        _, _, _, _, info = env.step(np.zeros(2))
    assert info["forward_speed_m_s"] < -0.05
    env.reset(seed=0, options={"initial_speed_m_s": 0.5})
    assert not env.data.eq_active.any()
