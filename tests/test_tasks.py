"""The six benchmark tasks: registration, spaces, rewards, randomised start, vectorisation."""

from __future__ import annotations

import math
import pickle
import subprocess
import sys
import warnings
from dataclasses import replace

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from gymnasium.wrappers import FlattenObservation

from wheelchair_core.errors import ConfigError
from wheelchair_env.chair_config import RiderConfig
from wheelchair_env.env import WheelchairEnv
from wheelchair_env.tasks import TASK_IDS, TASKS, get_task, register_tasks
from wheelchair_env.tasks.episode_stats import EpisodeStats, SuccessCriteria
from wheelchair_env.tasks.rewards import (
    Creep,
    Heading,
    MotorEffort,
    Overspeed,
    Progress,
    RiderEffort,
    Rollback,
    StepView,
    Tip,
)
from wheelchair_env.tasks.task_env import WheelchairTaskEnv

register_tasks()
SHORT = 300
"""Steps of the short rollouts (0.3 s: past settling, before any task's first push ends)."""


def _actions(n: int, seed: int = 7) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-0.3, 0.3, (n, 2)).astype(np.float32)


def test_registration_imports_no_mujoco():
    """Asserts that register_tasks() registers every id without importing MuJoCo."""
    code = ("import sys; from wheelchair_env.tasks import register_tasks, TASK_IDS; "
            "import gymnasium as gym; register_tasks(); "
            "assert all(i in gym.registry for i in TASK_IDS); print('mujoco' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == "False"


@pytest.mark.parametrize("env_id", TASK_IDS)
def test_each_task_is_registered_with_its_episode_length(env_id):
    """Asserts that each id's max_episode_steps is its spec's length at 1 kHz."""
    assert gym.spec(env_id).max_episode_steps == round(TASKS[env_id].episode_s * 1000)
    assert gym.spec(env_id).entry_point.startswith("wheelchair_env.tasks.envs:")


@pytest.mark.parametrize("env_id", TASK_IDS)
def test_check_env_passes_without_warnings(env_id):
    """Asserts that Gymnasium's env checker passes on every task with no warning."""
    env = gym.make(env_id, max_episode_steps=50).unwrapped
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env, skip_render_check=True)


@pytest.mark.parametrize("env_id", TASK_IDS)
def test_reward_is_the_sum_of_the_reward_terms_in_info(env_id):
    """Asserts that reward == Σ info['reward_*'] each step, with exactly the task's terms."""
    env = gym.make(env_id, max_episode_steps=SHORT)
    _, info = env.reset(seed=3)
    names = {f"reward_{t.name}" for t in TASKS[env_id].reward_terms}
    assert {k for k in info if k.startswith("reward_")} == names
    for a in _actions(SHORT):
        _, reward, terminated, truncated, info = env.step(a)
        terms = [v for k, v in info.items() if k.startswith("reward_")]
        assert {k for k in info if k.startswith("reward_")} == names
        assert reward == pytest.approx(sum(terms), abs=1e-12)  # same terms, float order only
        if terminated or truncated:
            break


def test_tipping_costs_the_tip_penalty_and_terminates():
    """Asserts that constant full forward torque tips TipOver, charging −100 on that step."""
    env = gym.make("WheelchairTipOver-v0", max_episode_steps=3000)
    env.reset(seed=0)
    for _ in range(3000):
        _, _, terminated, truncated, info = env.step(np.ones(2, np.float32))
        if terminated or truncated:
            break
    assert terminated and info["tipped"]
    assert info["reward_tip"] == -100.0 and not info["is_success"]


def test_same_seed_gives_the_same_episode_and_another_seed_another():
    """Asserts that an episode is a function of its seed (rider, push phase, observations)."""
    def roll(seed):
        env = gym.make("WheelchairHillClimb-v0", max_episode_steps=SHORT)
        obs, info = env.reset(seed=seed)
        out = [info["rider_mass_kg"], info["push_phase_s"]]
        for a in _actions(100):
            obs, r, *_ = env.step(a)
            out.append(r)
        return np.array(out), obs

    (a, obs_a), (b, obs_b), (c, _) = roll(5), roll(5), roll(6)
    np.testing.assert_array_equal(a, b)
    for k in obs_a:
        np.testing.assert_array_equal(obs_a[k], obs_b[k])
    assert a[0] != c[0] and a[1] != c[1]


def test_reset_noise_scale_zero_gives_the_exact_nominal_start():
    """Asserts that scale 0 gives the 75 kg rider, no push delay, rest, and seed-free physics."""
    ref = WheelchairEnv(terrain="ramp").chair
    trajectories = []
    for seed in (1, 2):
        env = gym.make("WheelchairHillClimb-v0", reset_noise_scale=0.0, sensors="ideal")
        _, info = env.reset(seed=seed)
        assert info["rider_mass_kg"] == 75.0 and info["push_phase_s"] == 0.0
        assert env.unwrapped.chair == ref
        assert info["forward_speed_m_s"] == pytest.approx(0.0, abs=1e-3)  # settled at rest
        trajectories.append([env.step(a)[0]["encoder"].copy() for a in _actions(200)])
    np.testing.assert_array_equal(trajectories[0], trajectories[1])


def test_drawn_rider_in_place_equals_a_freshly_compiled_chair():
    """Asserts that after reset the model and chair summary equal a rebuild with that rider."""
    env = gym.make("WheelchairTipOver-v0").unwrapped
    env.reset(seed=11)
    rider = env.start.rider
    assert rider.mass_kg != 75.0
    fresh = WheelchairEnv(terrain="step", terrain_params={"height_m": 0.05}, rider=rider)
    assert env.chair == fresh.chair
    assert env.chair.body_mass_kg == pytest.approx(fresh.chair.body_mass_kg)
    for name in ("body_mass", "body_pos", "body_inertia", "body_subtreemass", "dof_invweight0",
                 "body_invweight0", "dof_M0"):
        np.testing.assert_array_equal(getattr(env.model, name), getattr(fresh.model, name),
                                      err_msg=name)


@pytest.mark.parametrize("env_id", TASK_IDS)
def test_every_extreme_rider_of_the_ranges_stands_on_the_task_terrain(env_id):
    """Asserts that the 8 corner riders pass the standing and slope-stability checks."""
    env = gym.make(env_id).unwrapped
    for rider in TASKS[env_id].randomization.rider_corners():
        _, info = env.reset(seed=0, options={"rider": rider})
        assert info["rider_mass_kg"] == rider.mass_kg
        assert env.chair.static_stability_braked_rad > abs(info["slope_rad"]) + 0.05


def test_start_options_set_rolling_speed_heading_and_push_phase():
    """Asserts that reset options give the stated speed, heading and first-stroke delay."""
    env = gym.make("WheelchairCrossSlope-v0", reset_noise_scale=0.0)
    _, info = env.reset(seed=0, options={"initial_speed_m_s": 0.2, "initial_heading_rad": 0.01,
                                         "push_phase_s": 0.3})
    assert info["forward_speed_m_s"] == pytest.approx(0.2, rel=0.02)  # cos(slope) of 2°
    # turned about the surface normal, tilted 2°: the horizontal yaw is ≈ 0.01·cos 2°; the
    # braked chair also yaws by up to 0.1 mrad while settling on the cross slope (tyre creep).
    assert info["heading_rad"] == pytest.approx(0.01 * math.cos(math.radians(2.0)), abs=1e-4)
    pushes = []
    for _ in range(1000):
        _, _, _, _, info = env.step(np.zeros(2, np.float32))
        pushes.append(info["push_torque_nm"][0])
    t = np.arange(1, 1001) * 1e-3
    assert np.all(np.array(pushes)[t < 0.8 - 1e-9] == 0.0)  # start 0.5 s + phase 0.3 s
    assert max(pushes) > 10.0


def test_a_pickled_task_env_continues_the_same_episode():
    """Asserts that pickle round-trips a task env mid-episode (workers, SB3 SubprocVecEnv)."""
    env = gym.make("WheelchairHillClimb-v0", max_episode_steps=SHORT).unwrapped
    env.reset(seed=9)
    acts = _actions(50)
    for a in acts[:20]:
        env.step(a)
    clone = pickle.loads(pickle.dumps(env))
    for a in acts[20:]:
        assert env.step(a)[1] == clone.step(a)[1]
    assert clone.chair == env.chair


def test_unknown_reset_option_raises_a_config_error_listing_the_keys():
    """Asserts that a misspelt reset option is rejected with the allowed keys."""
    env = gym.make("WheelchairDescent-v0")
    with pytest.raises(ConfigError, match="initial_speed_m_s"):
        env.reset(seed=0, options={"initial_sped": 1.0})


def test_reset_noise_scale_out_of_range_raises():
    """Asserts that reset_noise_scale outside [0, 1] is rejected."""
    with pytest.raises(ConfigError, match="reset_noise_scale"):
        gym.make("WheelchairDescent-v0", reset_noise_scale=2.0)


def test_finish_distance_terminates_with_success():
    """Asserts that reaching finish_distance_m terminates the episode as a success."""
    spec = replace(get_task("WheelchairCourse-v0"), finish_distance_m=0.05,
                   success=SuccessCriteria(min_distance_m=0.05))
    env = WheelchairTaskEnv(spec, reset_noise_scale=0.0)
    env.reset(seed=0, options={"initial_speed_m_s": 0.5})
    for _ in range(1000):
        *_, terminated, _, info = env.step(np.zeros(2, np.float32))
        if terminated:
            break
    assert terminated and info["is_success"] and not info["tipped"]
    assert 0.05 <= env.episode_stats.distance_m < 0.06  # one step moves < 1 mm
    assert env.episode_stats.steps < 200


@pytest.mark.parametrize("env_id", TASK_IDS)
def test_sync_vector_env_equals_single_envs_with_the_same_seeds(env_id):
    """Asserts that make_vec(sync) gives the single-env rewards/obs for seeds s, s+1."""
    _vector_equals_single(env_id, "sync")


def test_async_vector_env_equals_single_envs_with_the_same_seeds():
    """Asserts that make_vec(async) gives the single-env rewards/obs for seeds s, s+1."""
    _vector_equals_single("WheelchairCrossSlope-v0", "async")


def _vector_equals_single(env_id: str, mode: str, steps: int = 100, seed: int = 21) -> None:
    acts = _actions(steps)
    venv = gym.make_vec(env_id, num_envs=2, vectorization_mode=mode, max_episode_steps=SHORT)
    try:
        vobs, _ = venv.reset(seed=seed)
        vrew = []
        for a in acts:
            vobs, r, *_ = venv.step(np.stack([a, a]))
            vrew.append(r)
    finally:
        venv.close()
    vrew = np.array(vrew)
    for i in range(2):
        env = gym.make(env_id, max_episode_steps=SHORT)
        obs, _ = env.reset(seed=seed + i)
        rew = []
        for a in acts:
            obs, r, *_ = env.step(a)
            rew.append(r)
        np.testing.assert_array_equal(vrew[:, i], rew)
        for k in obs:
            np.testing.assert_array_equal(vobs[k][i], obs[k])


@pytest.mark.parametrize("env_id", TASK_IDS)
def test_flattened_observation_runs_a_standard_rl_loop_with_autoreset(env_id):
    """Asserts that FlattenObservation gives Box(10) obs through episodes and resets."""
    env = FlattenObservation(gym.make(env_id, max_episode_steps=40))
    assert env.observation_space.shape == (10,)  # encoder 2 + gyro 3 + accel 3 + push 2
    obs, _ = env.reset(seed=0)
    env.action_space.seed(0)
    episodes = 0
    for _ in range(100):
        obs, reward, terminated, truncated, _ = env.step(env.action_space.sample())
        assert obs.shape == (10,) and np.all(np.isfinite(obs)) and np.isfinite(reward)
        if terminated or truncated:
            episodes += 1
            obs, _ = env.reset()
            assert obs in env.observation_space
    assert episodes == 2


@pytest.mark.parametrize("env_id", TASK_IDS)
def test_docstring_has_the_gymnasium_sections(env_id):
    """Asserts that each task class documents spaces, rewards, start, end, args, versions."""
    doc = gym.make(env_id).unwrapped.__doc__
    for section in ("## Description", "## Action Space", "## Observation Space", "## Rewards",
                    "## Starting State", "## Episode End", "## Arguments",
                    "## Version History"):
        assert section in doc
    for term in TASKS[env_id].reward_terms:
        assert f"reward_{term.name}" in doc


def _view(**kw) -> StepView:
    base = {"delta_distance_m": 0.0, "speed_m_s": 0.0, "rider_power_w": 0.0,
            "motor_fraction": (0.0, 0.0), "heading_drift_rad": 0.0, "tipped": False,
            "dt": 0.001}
    return StepView(**{**base, **kw})


def test_reward_terms_match_their_formulas():
    """Asserts each term's value on a hand-computed step (signs: penalties ≤ 0)."""
    assert Progress()(_view(delta_distance_m=0.002)) == pytest.approx(0.002)
    assert RiderEffort()(_view(rider_power_w=50.0)) == pytest.approx(-0.01 * 50 * 0.001)
    assert Tip()(_view(tipped=True)) == -100.0 and Tip()(_view()) == 0.0
    assert Rollback()(_view(delta_distance_m=-0.001)) == pytest.approx(-0.001)
    assert Rollback()(_view(delta_distance_m=0.001)) == 0.0
    assert Creep()(_view(delta_distance_m=0.001)) == pytest.approx(-0.001)
    assert MotorEffort()(_view(motor_fraction=(1.0, -1.0))) == pytest.approx(-0.001)
    assert Overspeed()(_view(speed_m_s=-2.0)) == pytest.approx(-10 * 0.5 * 0.001)
    assert Overspeed()(_view(speed_m_s=1.4)) == 0.0
    assert Heading()(_view(heading_drift_rad=-0.1)) == pytest.approx(-10 * 0.1 * 0.001)


def test_episode_stats_rollback_is_the_largest_retreat_from_the_furthest_point():
    """Asserts rollback/distance/heading drift on a scripted sequence (scenario definitions)."""
    stats = EpisodeStats(0.001)
    stats.start({"distance_m": 0.0, "heading_rad": 3.1})
    step = {"rider_power_w": 0.0, "motor_torque_nm": np.zeros(2),
            "wheel_speed_rad_s": np.zeros(2), "pitch_rate_rad_s": 0.0,
            "forward_speed_m_s": 1.0, "tipped": False}
    for d, h in ((1.0, 3.1), (0.5, 3.1), (2.0, 3.1), (1.2, -3.1)):
        stats.update({**step, "distance_m": d, "heading_rad": h})
    m = stats.metrics()
    assert m["rollback_m"] == pytest.approx(0.8) and m["distance_m"] == pytest.approx(1.2)
    assert m["heading_drift_rad"] == pytest.approx(2 * np.pi - 6.2)  # wrapped to ±π


@pytest.mark.parametrize("seed", [7, None])
@pytest.mark.parametrize("options, field", [
    ({"initial_speed_m_s": 9.0}, "options.initial_speed_m_s"),
    ({"push_phase_s": -1.0}, "options.push_phase_s"),
    ({"push_phase_s": "x"}, "options.push_phase_s"),
    ({"rider": "heavy"}, "options.rider"),
    ({"rider": RiderConfig(mass_kg=90.0), "push_phase_s": math.inf}, "options.push_phase_s"),
    # refused only once the model has the rider, after the draw (the generator moved on)
    ({"rider": RiderConfig(mass_kg=20.0, com_forward_m=0.0, com_height_m=0.7)},
     "terrain slope"),
    ({"rider": RiderConfig(mass_kg=200.0, com_forward_m=-0.1)}, "rider.com_forward_m"),
    (5, "options = 5"),  # these three raised TypeError / ValueError naming nothing
    ("abc", "options = 'abc'"),
    ({1: 0.2, "bogus": 1}, "options.1"),
])
def test_a_refused_task_reset_names_the_option_and_changes_nothing(options, field, seed):
    """Asserts a bad reset option raises a ConfigError naming it, and leaves the rider, the
    push, the state and the generator as they were, seeded or not: the next unseeded reset
    equals that of a twin env that never saw the refused one."""
    env = gym.make("WheelchairHillClimb-v0", max_episode_steps=SHORT).unwrapped
    twin = gym.make("WheelchairHillClimb-v0", max_episode_steps=SHORT).unwrapped
    env.reset(seed=1)
    twin.reset(seed=1)
    before = (env.physics.config.rider, env.push_model, env.data.qpos.copy())
    with pytest.raises(ConfigError, match=field.replace(".", r"\.")):
        env.reset(seed=seed, options=options)
    assert env.np_random_seed == twin.np_random_seed == 1
    assert (env.physics.config.rider, env.push_model) == before[:2]
    np.testing.assert_array_equal(env.data.qpos, before[2])
    obs, info = env.reset()
    obs_twin, info_twin = twin.reset()
    np.testing.assert_array_equal(obs["gyro"], obs_twin["gyro"])
    assert info["rider_mass_kg"] == info_twin["rider_mass_kg"]


def _step_into_a_physics_error(env, steps):
    """Step ``steps`` times with motors off, then once from a NaN velocity (MuJoCo warns and
    resets the state); returns that step's outputs."""
    zero = np.zeros(2, np.float32)
    for _ in range(steps):
        env.step(zero)
    env.unwrapped.data.qvel[0] = np.nan
    return env.step(zero)


def test_a_step_that_ends_on_a_physics_error_credits_no_progress_and_no_success():
    """Asserts that the step ending on a MuJoCo warning terminates with no progress, creep,
    rider effort or success, charges the action's motor effort, and leaves the episode's
    metrics at the last valid step: MuJoCo has reset the state it reports (after 5 s of creep
    on HoldOnHill the step scored the creep back to the initial pose, and a success). After
    0.1 s the last valid state is a success (barely crept): the error step is not."""
    action = np.array([0.3, 0.3], np.float32)
    env = gym.make("WheelchairHoldOnHill-v0")
    env.reset(seed=0)
    stats = env.unwrapped.episode_stats
    for _ in range(100):
        _, _, _, _, info = env.step(action)
    assert info["is_success"] is True
    before = stats.metrics()
    env.unwrapped.data.qvel[0] = np.nan
    _, reward, terminated, _, info = env.step(action)
    assert "physics_error" in info and terminated and info["is_success"] is False
    assert info["reward_creep"] == 0.0 and reward == info["reward_motor_effort"] < 0.0
    after = stats.metrics()
    assert after.pop("simulated_s") == pytest.approx(before.pop("simulated_s") + 0.001)
    assert after == before and before["distance_m"] != 0.0  # the stats kept the valid state


def test_custom_rider_ranges_are_checked_when_the_env_is_made():
    """Asserts that ranges reaching past a valid rider are refused by Randomization, and
    ranges with a rider the terrain cannot hold by the env's construction, naming
    randomization (they were refused only at the reset that drew such a rider; an unseeded
    reset then retried with the same draw)."""
    from wheelchair_env.tasks.randomization import Randomization

    with pytest.raises(ConfigError, match=r"randomization \(its extreme rider.mass_kg\)"):
        Randomization(nominal_rider=RiderConfig(mass_kg=60.0), rider_mass_kg=50.0)
    wide = Randomization(nominal_rider=RiderConfig(mass_kg=60.0, com_forward_m=0.06),
                         rider_com_forward_m=0.05, rider_com_height_m=0.1)
    with pytest.raises(ConfigError, match="randomization = 'the extreme rider"):
        gym.make("WheelchairHillClimb-v0", randomization=wide)
    ok = gym.make("WheelchairHillClimb-v0", randomization=Randomization(rider_mass_kg=10.0))
    assert ok.unwrapped.physics.config.rider == RiderConfig()  # nominal again after the check
    _, info = ok.reset(seed=0)
    assert 65.0 <= info["rider_mass_kg"] <= 85.0


def test_the_base_env_credits_no_progress_for_a_physics_error_step():
    """Asserts that WheelchairEnv's reward_progress is 0 on the step MuJoCo reset (it was the
    distance back to the model's initial pose)."""
    env = WheelchairEnv(terrain="ramp", push="none")
    env.reset(seed=0)
    _, _, terminated, _, info = _step_into_a_physics_error(env, 2000)
    assert terminated and "physics_error" in info and info["reward_progress"] == 0.0


def test_push_phase_is_refused_in_a_task_without_strokes():
    """Asserts push_phase_s on HoldOnHill (no push) is an error, not silently ignored."""
    env = gym.make("WheelchairHoldOnHill-v0").unwrapped
    with pytest.raises(ConfigError, match="push strokes"):
        env.reset(seed=0, options={"push_phase_s": 0.2})
