"""The native vector envs: env i of N seeded s equals a single env seeded s + i, bit for bit."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import wheelchair_env  # noqa: F401 (registers the ids)
from wheelchair_core.errors import ConfigError
from wheelchair_env.chair_config import RiderConfig
from wheelchair_env.env import WheelchairEnv
from wheelchair_env.faults import BiasStep, Dropout, NoiseBurst, Stuck
from wheelchair_env.push import PushStrokes
from wheelchair_env.sensors import SensorConfig
from wheelchair_env.tasks import TASK_IDS
from wheelchair_env.terrain import PRESETS
from wheelchair_env.vector_env import WheelchairVectorEnv

FAULTS = SensorConfig(faults=(
    Dropout("accelerometer", 0.004, end_s=0.008, index=1), Stuck("encoder", 0.006),
    NoiseBurst("gyro", 0.002, 0.05), BiasStep("pushrim_torque", 0.003, 2.0, index=0)))


def _same(a, b) -> bool:
    """Bit-for-bit equal values (NaN equal to NaN, and of the same type for Python scalars)."""
    a, b = np.asarray(a), np.asarray(b)
    return np.array_equal(a, b, equal_nan=a.dtype.kind == "f" and b.dtype.kind == "f")


def _assert_step_equal(vec, singles, i, single_out):
    """Env i of the vector outputs ``vec`` equals the single env's ``single_out``, and the
    vector info's masks say which keys the single env's info has."""
    vobs, vrew, vterm, vtrunc, vinfo = vec
    obs, rew, term, trunc, info = single_out
    for k in obs:
        assert _same(vobs[k][i], obs[k]), k
    assert vrew[i] == rew and vterm[i] == term and vtrunc[i] == trunc
    keys = {k for k in vinfo if not k.startswith("_") and vinfo[f"_{k}"][i]}
    assert keys == set(info)
    for k, value in info.items():
        assert _same(vinfo[k][i], value), k


def _compare(make_vec, make_single, n, seed, actions):
    """Step a vector env of n and n single envs (seeds seed + i) with the same actions, each
    single env reset (unseeded) on the step after it ended, as next-step autoreset does; all
    outputs compared. Returns the number of autoresets seen."""
    venv = make_vec()
    singles = [make_single() for _ in range(n)]
    vobs, vinfo = venv.reset(seed=seed)
    for i, env in enumerate(singles):
        obs, info = env.reset(seed=seed + i)
        _assert_step_equal((vobs, np.zeros(n), np.zeros(n, bool), np.zeros(n, bool), vinfo),
                           singles, i, (obs, 0.0, False, False, info))
    done = [False] * n
    resets = 0
    for a in actions:
        out = venv.step(a)
        for i, env in enumerate(singles):
            if done[i]:
                obs, info = env.reset()
                single = (obs, 0.0, False, False, info)
                resets += 1
            else:
                single = env.step(a[i])
            done[i] = single[2] or single[3]
            _assert_step_equal(out, singles, i, single)
    return resets


def _actions(steps, n, seed=0, low=-0.5, high=1.0):
    return np.random.default_rng(seed).uniform(low, high, (steps, n, 2)).astype(np.float32)


@pytest.mark.parametrize("n", [1, 3, 8])
@pytest.mark.parametrize("preset", PRESETS)
def test_env_i_of_n_equals_a_single_env_seeded_s_plus_i_on_every_terrain_with_faults(preset,
                                                                                     n):
    """Asserts bit-identical observations, rewards, terminations and info (masks included)
    for every env of N = 1, 3, 8 on each terrain preset, with all four sensor faults active
    and an episode length that forces an autoreset."""
    kw = {"terrain": preset, "sensors": FAULTS}
    resets = _compare(
        lambda: gym.make_vec("WheelchairSlope-v0", num_envs=n, max_episode_steps=8,
                             vectorization_mode="vector_entry_point", **kw),
        lambda: gym.make("WheelchairSlope-v0", max_episode_steps=8, **kw),
        n, 11, _actions(12, n))
    assert resets == n


def test_a_tip_over_terminates_env_i_as_the_single_env_and_it_autoresets():
    """Asserts that a hard push with full motor command on a ramp tips each chair on the step
    the single env tips, with the same penalty, and that the next step resets it."""
    kw = {"terrain": "ramp", "push": PushStrokes.single(120.0, 0.0, 1.0)}
    venv = WheelchairVectorEnv(3, **kw)
    actions = np.ones((260, 3, 2))
    _compare(lambda: venv, lambda: WheelchairEnv(**kw), 3, 0, actions)
    assert venv.batch.steps.max() < 20  # every chair tipped (≈ 245 steps) and restarted


@pytest.mark.parametrize("env_id", TASK_IDS)
def test_task_vector_env_equals_the_single_task_env_with_per_env_randomised_riders(env_id):
    """Asserts that env i of a task's vector env (N = 3) equals the single task env seeded
    s + i through an autoreset, each env with its own drawn rider."""
    venv = gym.make_vec(env_id, num_envs=3, vectorization_mode="vector_entry_point",
                        max_episode_steps=6)
    _compare(lambda: venv, lambda: gym.make(env_id, max_episode_steps=6), 3, 5,
             _actions(9, 3, low=-0.2, high=0.6))
    masses = {ph.config.rider.mass_kg for ph in venv.unwrapped.batch.physics}
    assert len(masses) == 3


def test_per_env_riders_equal_single_envs_with_those_riders():
    """Asserts that a sequence of N riders gives env i the single env of rider i."""
    riders = [RiderConfig(mass_kg=m) for m in (55.0, 75.0, 95.0)]
    venv = WheelchairVectorEnv(3, terrain="ramp", rider=riders)
    venv.reset(seed=[4, 9, 2])
    singles = [WheelchairEnv(terrain="ramp", rider=r) for r in riders]
    for env, s in zip(singles, (4, 9, 2), strict=True):
        env.reset(seed=s)
    for a in _actions(20, 3):
        out = venv.step(a)
        for i, env in enumerate(singles):
            _assert_step_equal(out, singles, i, env.step(a[i]))
    assert [m.body_mass.sum() for m in venv.models] == [e.model.body_mass.sum()
                                                         for e in singles]
    assert len(venv.datas) == 3


def test_vector_env_spaces_and_autoreset_follow_gymnasium():
    """Asserts batched spaces, NEXT_STEP autoreset metadata, observations inside the batched
    space, and that the step after an episode end returns the reset observation with reward
    0, not terminated or truncated."""
    venv = gym.make_vec("WheelchairSlope-v0", num_envs=2, vectorization_mode="vector_entry_point",
                        max_episode_steps=3)
    assert venv.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    assert venv.action_space.shape == (2, 2)
    assert venv.single_observation_space["gyro"].shape == (3,)
    assert venv.observation_space["gyro"].shape == (2, 3)
    obs, _ = venv.reset(seed=0)
    assert obs in venv.observation_space
    for _ in range(3):
        obs, reward, terminated, truncated, _ = venv.step(np.zeros((2, 2), np.float32))
    assert truncated.all() and not terminated.any()
    obs, reward, terminated, truncated, info = venv.step(np.zeros((2, 2), np.float32))
    assert not (terminated | truncated).any() and np.array_equal(reward, [0.0, 0.0])
    assert np.array_equal(info["time_s"], [0.0, 0.0]) and obs in venv.observation_space
    with pytest.raises(ValueError, match="shape"):
        venv.step(np.zeros(2))
    venv.close()


@pytest.mark.parametrize("seed", [7, None])
def test_a_refused_rider_in_options_puts_the_vector_task_envs_generators_back(seed):
    """Asserts that a task vector env refusing a rider given in options (known only after the
    draw) leaves every env's generator as it was, seeded or not, as the single task env does:
    the next unseeded reset equals that of a twin vector env that never saw the refused one."""
    make = lambda: gym.make_vec("WheelchairHillClimb-v0", num_envs=2,  # noqa: E731
                                vectorization_mode="vector_entry_point", max_episode_steps=6)
    venv, twin = make(), make()
    venv.reset(seed=1)
    twin.reset(seed=1)
    light = RiderConfig(mass_kg=20.0, com_forward_m=0.0, com_height_m=0.7)  # tips on the hill
    with pytest.raises(ConfigError, match="terrain slope"):
        venv.reset(seed=seed, options={"rider": light})
    obs, info = venv.reset()
    obs_twin, info_twin = twin.reset()
    np.testing.assert_array_equal(obs["gyro"], obs_twin["gyro"])
    np.testing.assert_array_equal(info["rider_mass_kg"], info_twin["rider_mass_kg"])
