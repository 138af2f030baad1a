"""The evaluation harness and its policy adapters."""

from __future__ import annotations

import math
import threading

import numpy as np
import pytest
from gymnasium import spaces

from controllers import make_controller
from controllers.base import Controller, ControllerRecord
from scenarios.eval_policies import (
    ControllerPolicy,
    RandomPolicy,
    SB3Policy,
    make_policy,
)
from scenarios.evaluation import (
    EnvCache,
    evaluate,
    plan_batches,
    run_episode,
    run_units,
    unit_cost,
)
from scenarios.pool import start_method
from wheelchair_core.errors import ConfigError

TASK = "WheelchairCrossSlope-v0"
STEPS = 200
"""Steps per test episode (0.2 s): enough for the harness, the physics is tested elsewhere."""


def zero_policy(observation):
    """Module-level (picklable) policy: motors off."""
    return np.zeros(2, np.float32)


class FullThrottle:
    """Both motors at full forward torque, for one episode or a batch (picklable)."""

    def reset(self, env, seed) -> None:
        self.shape = (2,)

    def reset_batch(self, vec_env, seeds) -> None:
        self.shape = (len(seeds), 2)

    def __call__(self, observation):
        return np.ones(self.shape, np.float32)


def test_evaluate_runs_the_episodes_with_consecutive_seeds_deterministically():
    """Asserts that episode i uses seed seed+i and a second run gives identical results."""
    a = evaluate(zero_policy, TASK, episodes=3, seed=10, max_episode_steps=STEPS)
    b = evaluate(zero_policy, TASK, episodes=3, seed=10, max_episode_steps=STEPS)
    assert [e.seed for e in a.episodes] == [10, 11, 12]
    assert all(e.length == STEPS and not e.terminated for e in a.episodes)
    assert a == b
    assert len({e.episode_return for e in a.episodes}) == 3  # the start is randomised per seed
    assert a.policy == "zero_policy"


def test_summary_is_mean_and_population_std_of_the_episodes():
    """Asserts that summary() return/rates equal numpy on the per-episode values."""
    r = evaluate(zero_policy, TASK, episodes=3, seed=0, max_episode_steps=STEPS)
    s = r.summary()
    returns = [e.episode_return for e in r.episodes]
    assert s["return_mean"] == pytest.approx(np.mean(returns))
    assert s["return_std"] == pytest.approx(np.std(returns))
    assert s["success_rate"] == np.mean([e.success for e in r.episodes])
    assert s["tip_rate"] == 0.0 and s["episodes"] == 3
    assert s["rider_work_j_mean"] == pytest.approx(
        np.mean([e.metrics["rider_work_j"] for e in r.episodes]))


def test_two_jobs_give_the_same_results_as_one():
    """Asserts that episodes run in 2 worker processes equal the in-process run."""
    one = evaluate("random", TASK, episodes=2, seed=4, max_episode_steps=STEPS, jobs=1)
    two = evaluate("random", TASK, episodes=2, seed=4, max_episode_steps=STEPS, jobs=2)
    assert one == two


def test_an_episode_on_a_reused_env_equals_one_on_a_fresh_env():
    """Asserts that cached-env episodes, in any order, equal fresh-env episodes bit for bit."""
    fresh = {s: run_episode("random", TASK, s, max_episode_steps=STEPS) for s in (0, 1)}
    cache = EnvCache()
    try:
        reused = [run_episode("random", TASK, s, max_episode_steps=STEPS, cache=cache)
                  for s in (1, 0, 1)]
    finally:
        cache.close()
    assert reused == [fresh[1], fresh[0], fresh[1]]
    assert fresh[0].metrics != fresh[1].metrics  # riders (and so the episodes) differ by seed


def test_env_cache_keeps_one_env_per_task_length_and_kwargs():
    """Asserts that equal arguments give the same env, other ones another, unhashable none."""
    cache = EnvCache(size=2)
    try:
        a, keep = cache.get(TASK, STEPS, {})
        assert keep and cache.get(TASK, STEPS, {})[0] is a
        b, _ = cache.get(TASK, STEPS, {"reset_noise_scale": 0.0})
        assert b is not a
        cache.get(TASK, STEPS + 1, {})  # a third env: the oldest (a) is closed and dropped
        assert cache.get(TASK, STEPS, {})[0] is not a
        unhashable = {"reset_noise_scale": np.array(0.0)}  # built fresh, not kept
        env, keep = cache.get(TASK, STEPS, unhashable)
        assert not keep
        env.close()
    finally:
        cache.close()


def test_units_run_longest_first_in_a_pool_and_come_back_in_the_given_order():
    """Asserts that run_units(jobs=2) on units of mixed lengths equals jobs=1, in order."""
    units = [("random", TASK, s, n, {}) for s, n in ((0, 50), (1, 150), (2, 100))]
    assert [unit_cost(u) for u in units] == [50, 150, 100]
    assert unit_cost(("none", TASK, 0, None, {})) == 10_000  # the spec's 10 s at 1 kHz
    one = run_units(units, jobs=1)
    two = run_units(units, jobs=2)
    assert two == one and [e.length for e in two] == [50, 150, 100]


def test_units_started_by_a_forkserver_while_a_thread_runs_equal_jobs_1(monkeypatch):
    """Asserts that with another thread in the parent (no fork) the pool gives the same episodes."""
    monkeypatch.setattr(threading, "active_count", lambda: 2)  # as if a progress bar ran
    units = [("random", TASK, s, 50, {}) for s in (0, 1)]
    assert start_method() != "fork"
    assert run_units(units, jobs=2) == run_units(units, jobs=1)


def test_random_policy_is_seeded_from_the_episode_seed():
    """Asserts that the random floor repeats for a seed and differs between seeds."""
    r = evaluate("random", TASK, episodes=2, seed=0, max_episode_steps=STEPS,
                 env_kwargs={"reset_noise_scale": 0.0})
    again = evaluate("random", TASK, episodes=1, seed=1, max_episode_steps=STEPS,
                     env_kwargs={"reset_noise_scale": 0.0})
    assert r.episodes[1] == again.episodes[0]
    # with a noise-free start, only the policy's seed makes the two episodes differ
    assert r.episodes[0].episode_return != r.episodes[1].episode_return


class _RecordingController(Controller):
    """Motors off; remembers the chair it was reset with."""

    def __init__(self) -> None:
        self.chairs = []

    def reset(self, chair, dt: float) -> None:
        self.chairs.append((chair, dt))

    def act(self, observation):
        return np.zeros(2)

    @property
    def record(self) -> ControllerRecord:
        return ControllerRecord()


def test_controller_policy_is_reset_with_each_episodes_drawn_chair():
    """Asserts that a controller sees env.unwrapped.chair of the episode (the drawn rider)."""
    import gymnasium as gym

    ctrl = _RecordingController()
    pol = make_policy(ctrl)
    assert isinstance(pol, ControllerPolicy)
    env = gym.make(TASK, max_episode_steps=STEPS)
    masses = []
    for seed in (0, 1):
        _, info = env.reset(seed=seed)
        pol.reset(env, seed)
        masses.append(info["rider_mass_kg"])
        np.testing.assert_array_equal(pol(env.observation_space.sample()), [0.0, 0.0])
    body = [c.body_mass_kg for c, _ in ctrl.chairs]
    assert body[0] - body[1] == pytest.approx(masses[0] - masses[1])
    assert ctrl.chairs[0][1] == pytest.approx(0.001)


def test_named_baselines_run_through_the_controller_factory():
    """Asserts that 'none', 'conventional' and 'paper' evaluate (the factory's defaults)."""
    for name in ("none", "conventional", "paper"):
        assert isinstance(make_policy(name), ControllerPolicy)
        r = evaluate(name, TASK, episodes=1, seed=0, max_episode_steps=50)
        assert r.policy == name and math.isfinite(r.episodes[0].episode_return)
    assert isinstance(make_policy(make_controller("none")), ControllerPolicy)


class _FakeSB3Model:
    """SB3-shaped: observation_space, predict(obs, state, episode_start, deterministic)."""

    observation_space = spaces.Box(-np.inf, np.inf, (10,))

    def __init__(self) -> None:
        self.calls = []

    def predict(self, observation, state=None, episode_start=None, deterministic=False):
        self.calls.append((np.shape(observation), state, bool(episode_start[0]), deterministic))
        return np.full(2, 0.1, np.float32), (0 if state is None else state + 1)


class _SamplingSB3Model:
    """SB3-shaped and stochastic: with deterministic=False it samples from NumPy's global
    generator, as SB3 samples from torch's; set_random_seed seeds it, as SB3's does."""

    observation_space = spaces.Box(-np.inf, np.inf, (10,))

    def set_random_seed(self, seed):
        np.random.seed(seed)

    def predict(self, observation, state=None, episode_start=None, deterministic=False):
        a = np.zeros(2) if deterministic else np.random.uniform(-1.0, 1.0, 2)
        return a.astype(np.float32), state


def test_a_sampling_sb3_model_is_seeded_per_episode_so_jobs_do_not_change_it():
    """Asserts that a model sampling from a process-global generator gives the same episodes
    with jobs=1 and jobs=2 and from any global state beforehand (unseeded, its episodes 2-4
    differed between jobs=1 and jobs=2), and that the episodes differ from one another."""
    runs = []
    for jobs, global_seed in ((1, 0), (2, 0), (1, 123)):
        np.random.seed(global_seed)
        r = evaluate(SB3Policy(_SamplingSB3Model(), deterministic=False), TASK, episodes=3,
                     seed=0, max_episode_steps=50, jobs=jobs)
        runs.append([e.episode_return for e in r.episodes])
    assert runs[0] == runs[1] == runs[2]
    assert len(set(runs[0])) == 3


def test_a_sampling_sb3_model_takes_episode_seeds_beyond_32_bits():
    """Asserts that an episode seed ≥ 2**32 (evaluate allows up to 2**63 - 1) reaches the
    model's set_random_seed within NumPy's legacy range (it raised ValueError)."""
    r = evaluate(SB3Policy(_SamplingSB3Model(), deterministic=False), TASK, episodes=2,
                 seed=2**32 - 1, max_episode_steps=5)
    assert [e.seed for e in r.episodes] == [2**32 - 1, 2**32]


class _SocketHoldingPolicy:
    """A policy the pool can send (multiprocessing pickles sockets) and plain pickle cannot."""

    def __init__(self) -> None:
        import socket

        self.ends = socket.socketpair()

    def __call__(self, observation):
        return [0.0, 0.0]


def test_a_policy_the_pool_can_send_is_not_refused():
    """Asserts that the picklability check uses the pool's own pickler: a policy holding a
    socket (refused by pickle.dumps, sent by multiprocessing) runs with jobs=2."""
    import pickle

    policy = _SocketHoldingPolicy()
    with pytest.raises(TypeError):
        pickle.dumps(policy)
    r = evaluate(policy, TASK, episodes=2, max_episode_steps=5, jobs=2)
    assert [e.length for e in r.episodes] == [5, 5]
    for end in policy.ends:
        end.close()


def test_a_float64_action_steps_the_env_as_the_same_action_passed_to_step():
    """Asserts that an adapted callable's float64 or list action is not rounded to float32
    (its return differed from a plain env.step loop in the 9th digit), that a finite action
    beyond the bounds is clipped as env.step clips it (a float32 cast made 1e40 inf, an
    error), that Python numbers of other types pass as they do to env.step, and that a
    complex action is refused naming the action."""
    import gymnasium as gym

    from scenarios.eval_policies import CallablePolicy

    env = gym.make(TASK, max_episode_steps=40)
    from fractions import Fraction

    for action in ([0.1, 0.1], np.array([0.1, 0.1]), np.array([1e40, -0.3]),
                   [Fraction(1, 10), Fraction(-3, 10)], np.array([0.2, 0.1], dtype=object)):
        env.reset(seed=0)
        total, done = 0.0, False
        while not done:
            _, reward, term, trunc, _ = env.step(action)
            total += float(reward)
            done = term or trunc
        r = evaluate(lambda obs, a=action: a, TASK, episodes=1, seed=0, max_episode_steps=40)
        assert r.episodes[0].episode_return == total
    with pytest.raises(ConfigError, match="action"):
        CallablePolicy(lambda obs: np.array([0.1 + 1j, 0.0]))(None)


def test_a_policy_that_cannot_be_pickled_is_refused_before_a_pool_starts():
    """Asserts that jobs=2 with a lambda raises a ConfigError naming the policy and jobs=1
    (it raised a bare PicklingError from inside the pool), and that jobs=1 runs it."""
    with pytest.raises(ConfigError, match=r"policy = .*jobs=1"):
        evaluate(lambda obs: [0.0, 0.0], TASK, episodes=2, max_episode_steps=5, jobs=2)
    assert evaluate(lambda obs: [0.0, 0.0], TASK, episodes=2, max_episode_steps=5).episodes


def test_sb3_adapter_flattens_observations_and_threads_recurrent_state():
    """Asserts that SB3Policy flattens Dict obs for a Box model and passes state/episode_start."""
    model = _FakeSB3Model()
    pol = make_policy(model)
    assert isinstance(pol, SB3Policy)
    r = run_episode(pol, TASK, seed=0, max_episode_steps=3)
    assert r.length == 3
    assert model.calls == [((10,), None, True, True), ((10,), 0, False, True),
                           ((10,), 1, False, True)]


def test_unknown_policy_name_raises_a_config_error_listing_the_baselines():
    """Asserts that a misspelt baseline is rejected with the allowed names."""
    with pytest.raises(ConfigError, match="conventional"):
        make_policy("papr")
    with pytest.raises(ConfigError, match="callable"):
        make_policy(42)


def test_random_policy_needs_a_reset_first():
    """Asserts that calling the random floor before reset fails loudly."""
    with pytest.raises(RuntimeError, match="reset"):
        RandomPolicy()(None)


@pytest.mark.parametrize(("kwargs", "field"), [
    ({"episodes": True}, "episodes"), ({"episodes": 0}, "episodes"),
    ({"seed": True}, "seed"), ({"seed": -1}, "seed"), ({"seed": 1.5}, "seed"),
    ({"jobs": 1.5}, "jobs"), ({"jobs": "2"}, "jobs"), ({"jobs": True}, "jobs"),
    ({"max_episode_steps": 2.0}, "max_episode_steps"), ({"name": 5}, "name"),
])
def test_evaluate_refuses_arguments_of_the_wrong_type_naming_them(kwargs, field):
    """Asserts evaluate() raises ConfigError naming the argument for a bool, float or string
    where an integer is needed (they were accepted, or failed inside Gymnasium), before any
    episode runs."""
    with pytest.raises(ConfigError, match=field):
        evaluate("none", "WheelchairDescent-v0", **{"episodes": 1, **kwargs})


@pytest.mark.parametrize("policy", ["paper", "random", "none"])
def test_batched_episodes_equal_episodes_run_alone_bit_for_bit(policy):
    """Asserts that evaluating 5 episodes in lockstep batches of 1, 2 and 5 (and in batches
    over two processes) gives the same returns, lengths, success and metrics, to the bit."""
    runs = [evaluate(policy, "WheelchairHillClimb-v0", episodes=5, seed=3, max_episode_steps=120,
                     batch_size=b, jobs=j) for b, j in ((1, 1), (2, 1), (5, 1), (2, 2))]
    for other in runs[1:]:
        assert other.episodes == runs[0].episodes


def test_an_episode_that_ends_early_leaves_its_batch_alone():
    """Asserts that in a batch where one episode tips over early (a full motor command on a
    hard push), that episode's result equals the same episode run alone, and the others run
    to the full length."""
    units = [(FullThrottle(), "WheelchairTipOver-v0", s, 1500, {}) for s in range(3)]
    alone = [run_units([u], batch_size=1)[0] for u in units]
    batched = run_units(units, batch_size=3)
    assert batched == alone
    assert min(r.length for r in alone) < 1500  # somebody tipped early: the case is covered


def test_plan_batches_groups_consecutive_units_of_one_batchable_policy():
    """Asserts that batches hold consecutive units of the same policy, task, length and
    kwargs up to the batch size, and that a plain callable runs alone."""
    units = [("paper", TASK, s, 10, {}) for s in range(5)]
    units += [("paper", TASK, 9, 20, {}), (zero_policy, TASK, 0, 10, {}),
              (zero_policy, TASK, 1, 10, {})]
    assert plan_batches(units, 2) == [[0, 1], [2, 3], [4], [5], [6], [7]]


def test_batch_size_out_of_range_is_refused_naming_it():
    """Asserts that a batch size of 0 is a ConfigError naming batch_size."""
    with pytest.raises(ConfigError, match="batch_size"):
        evaluate("none", TASK, episodes=1, max_episode_steps=5, batch_size=0)
