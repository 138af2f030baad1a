"""Policies for :func:`scenarios.evaluation.evaluate`: adapters to one small interface.

An evaluation policy has ``reset(env, seed)`` (called after every ``env.reset``, so it sees the
episode's drawn chair in ``env.unwrapped.chair``) and ``__call__(observation) -> action``.
:func:`make_policy` adapts what people bring:

* a baseline name: ``"none"``, ``"conventional"``, ``"paper"`` (controllers with their default
  parameters, β and Bd included) or ``"random"`` (the floor);
* a controller from ``controllers/`` (:class:`ControllerPolicy`, via ``controllers.as_policy``);
* a Stable-Baselines3-style model with ``.predict(obs, state, episode_start, deterministic)``
  (:class:`SB3Policy`; flattens the Dict observation when the model was trained on
  ``FlattenObservation``);
* any ``obs -> action`` callable (:class:`CallablePolicy`).

A policy that can run several episodes at once (the baselines, a controller, the random policy,
a deterministic SB3 model) also has ``reset_batch(vec_env, seeds)``, after the native vector
env's ``reset(seed=seeds)``, and is then called with the batched observation ((N, k) arrays) and
returns (N, 2) actions; row i is what the policy gives episode i alone, bit for bit, so an
evaluation's results do not depend on its batch size. Any other policy runs one episode at a
time. For ``jobs > 1`` the policy is pickled into worker processes: pass a name, or an object of an
importable class / a module-level function (checked before any episode runs). Results are the
same for any ``jobs`` when what a policy does in an episode follows from its ``reset(env,
seed)`` and the observations: a policy that draws from a process-global generator
(``np.random``, torch) or carries state from one episode to the next depends on which episodes
share a process (the baselines, :class:`RandomPolicy` and a sampling :class:`SB3Policy` are
seeded per episode).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol, runtime_checkable

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from wheelchair_core.errors import ConfigError

BASELINES: tuple[str, ...] = ("none", "conventional", "paper", "random")
"""The shipped baselines, in leaderboard order."""

RANDOM_STREAM = 0x52414E44
"""Extra entropy word of the random policy's generator (``default_rng([RANDOM_STREAM, seed])``),
so its actions are independent of the env's draws from the same episode seed."""


@runtime_checkable
class EvalPolicy(Protocol):
    """What :func:`~scenarios.evaluation.evaluate` runs."""

    def reset(self, env: gym.Env, seed: int) -> None:
        """Start an episode of ``env`` (already reset with ``seed``)."""

    def __call__(self, observation: Any) -> np.ndarray:
        """The action for one observation."""


def batchable(policy: Any) -> bool:
    """Whether ``policy`` (an :class:`EvalPolicy`) can run a batch of episodes at once: it has
    ``reset_batch(vec_env, seeds)`` and does not refuse it (``supports_batch``, default True)."""
    return callable(getattr(policy, "reset_batch", None)) and bool(
        getattr(policy, "supports_batch", True))


def vector_chairs(vec_env: Any) -> list[Any]:
    """The chair summary of each env of a native vector env, after its reset."""
    return list(vec_env.unwrapped.chairs)


_FLOAT_ACTION_DTYPES = (np.dtype(np.float32), np.dtype(np.float64))
"""The dtypes ``WheelchairEnv.step`` takes as they are (its ``_FLOAT_DTYPES``; not imported
from there, which would load MuJoCo with this pure-Python module)."""


def as_action(action: Any) -> np.ndarray:
    """A policy's output as the env takes it: a float32 or float64 array as it is, anything
    else (a list, a tuple, an integer array) as float64, so an adapted policy steps the env
    exactly as the same output passed to ``env.step`` does (a float32 cast would round a
    float64 action, and turn a finite out-of-range value into inf).

    Raises:
        ConfigError: a complex or non-numeric action (``action``).
    """
    if type(action) is np.ndarray and action.dtype in _FLOAT_ACTION_DTYPES:
        return action
    a = np.asarray(action)
    if a.dtype.kind in "biuf":
        return a.astype(np.float64)
    if a.dtype.kind == "O":  # Python numbers of other types (Fraction, Decimal), as env.step
        try:
            return np.asarray(a, dtype=np.float64)
        except (TypeError, ValueError):
            pass
    raise ConfigError("action", action, f"real numbers (got dtype {a.dtype})")


class CallablePolicy:
    """Any ``obs -> action`` function; its ``reset(env, seed)`` is called if it has one.

    Args:
        fn: the function.
    """

    def __init__(self, fn: Callable[[Any], Any]) -> None:
        if not callable(fn):
            raise ConfigError("policy", fn, "a callable obs -> action")
        self.fn = fn

    def reset(self, env: gym.Env, seed: int) -> None:
        hook = getattr(self.fn, "reset", None)
        if callable(hook):
            hook(env, seed)

    def __call__(self, observation: Any) -> np.ndarray:
        return as_action(self.fn(observation))


class ControllerPolicy:
    """A controller (``controllers.base.Controller``) driving the hub motors.

    At every reset the controller is reset with the episode's chair summary and control
    period (``controllers.as_policy``), so it sees the drawn rider.

    Args:
        controller: a Controller, or a name for ``controllers.make_controller``.
        **params: the controller's parameters when ``controller`` is a name.
    """

    def __init__(self, controller: Any, **params: Any) -> None:
        if isinstance(controller, str):
            from controllers import make_controller

            controller = make_controller(controller, **params)
        elif params:
            raise ConfigError("params", params, "none when a Controller instance is given")
        self.controller = controller
        self._fn: Callable[[Any], np.ndarray] | None = None

    def reset(self, env: gym.Env, seed: int) -> None:
        from controllers import as_policy

        u = env.unwrapped
        self._fn = as_policy(self.controller, u.chair, u.control_dt)

    def reset_batch(self, vec_env: Any, seeds: list[int]) -> None:
        """Reset the controller for the N chairs of ``vec_env`` (one batched controller)."""
        from controllers import as_policy

        self._fn = as_policy(self.controller, vector_chairs(vec_env),
                             vec_env.unwrapped.control_dt)

    def __call__(self, observation: Any) -> np.ndarray:
        if self._fn is None:
            raise RuntimeError("ControllerPolicy.reset(env, seed) must come before a call")
        return self._fn(observation)


class SB3Policy:
    """A Stable-Baselines3-style model: ``model.predict(obs, state=, episode_start=,
    deterministic=) -> (action, state)``; recurrent state is kept within an episode.

    With ``deterministic=False`` the model samples its actions from process-global random
    generators (SB3: torch's and NumPy's); at every reset the model is then seeded from the
    episode seed with its ``set_random_seed(seed mod 2**32)`` (SB3 models have it), so the sampled
    episodes are reproducible and do not depend on how ``jobs`` splits them. A model without
    that method is not seeded: its sampled episodes then depend on the process they run in.

    Args:
        model: the model.
        deterministic: passed to ``predict``. Default True (evaluation).
        flatten: flatten the Dict observation with ``gymnasium.spaces.flatten``; None (default):
            when the model's ``observation_space`` is a Box and the env's a Dict.
    """

    def __init__(self, model: Any, *, deterministic: bool = True,
                 flatten: bool | None = None) -> None:
        if not callable(getattr(model, "predict", None)):
            raise ConfigError("model", model, "an object with .predict(obs, deterministic=...)")
        self.model = model
        self.deterministic = bool(deterministic)
        self.flatten = flatten
        self._space: spaces.Space | None = None
        self._state: Any = None
        self._start = True
        self._states: list[Any] | None = None  # per episode of a batch
        self._starts: list[bool] = []

    @property
    def supports_batch(self) -> bool:
        """Deterministic models only: a sampling model is seeded per episode (see above)."""
        return self.deterministic

    def _use_space(self, space: spaces.Space) -> None:
        flatten = self.flatten
        if flatten is None:
            flatten = isinstance(getattr(self.model, "observation_space", None), spaces.Box) \
                and isinstance(space, spaces.Dict)
        self._space = space if flatten else None

    def reset_batch(self, vec_env: Any, seeds: list[int]) -> None:
        """Start N deterministic episodes; each row is predicted alone (a batched forward
        pass may round differently from a single one, and the results must not depend on
        the batch)."""
        self._use_space(vec_env.single_observation_space)
        self._states = [None] * len(seeds)
        self._starts = [True] * len(seeds)

    def reset(self, env: gym.Env, seed: int) -> None:
        self._use_space(env.observation_space)
        self._states = None
        self._state = None
        self._start = True
        seeder = getattr(self.model, "set_random_seed", None)
        if not self.deterministic and callable(seeder):
            seeder(int(seed) % 2**32)  # SB3 seeds NumPy's legacy generator: below 2**32

    def _predict(self, observation: Any, state: Any, start: bool) -> tuple[np.ndarray, Any]:
        x = spaces.flatten(self._space, observation) if self._space is not None else observation
        action, state = self.model.predict(x, state=state, episode_start=np.array([start]),
                                           deterministic=self.deterministic)
        return as_action(action), state

    def __call__(self, observation: Any) -> np.ndarray:
        if self._states is None:
            action, self._state = self._predict(observation, self._state, self._start)
            self._start = False
            return action
        rows = []
        for i in range(len(self._states)):
            row = {k: v[i] for k, v in observation.items()} if isinstance(observation, dict) \
                else observation[i]
            action, self._states[i] = self._predict(row, self._states[i], self._starts[i])
            self._starts[i] = False
            rows.append(np.asarray(action, dtype=np.float64).reshape(-1))
        return np.stack(rows)


class RandomPolicy:
    """Uniform random actions over the action space: the floor of the leaderboard.

    Seeded from the episode seed (``default_rng([RANDOM_STREAM, seed])``), so a run is
    reproducible and independent of the number of worker processes.
    """

    def __init__(self) -> None:
        self._rngs: list[np.random.Generator] | None = None
        self._batched = False
        self._low = self._high = np.zeros(0)

    def reset(self, env: gym.Env, seed: int) -> None:
        self._rngs = [np.random.default_rng([RANDOM_STREAM, int(seed)])]
        self._batched = False
        self._low = env.action_space.low.astype(np.float64)
        self._high = env.action_space.high.astype(np.float64)

    def reset_batch(self, vec_env: Any, seeds: list[int]) -> None:
        """One generator per episode, seeded from its own seed (as :meth:`reset`)."""
        self._rngs = [np.random.default_rng([RANDOM_STREAM, int(s)]) for s in seeds]
        self._batched = True
        self._low = vec_env.single_action_space.low.astype(np.float64)
        self._high = vec_env.single_action_space.high.astype(np.float64)

    def __call__(self, observation: Any) -> np.ndarray:
        if self._rngs is None:
            raise RuntimeError("RandomPolicy.reset(env, seed) must come before a call")
        rows = np.stack([r.uniform(self._low, self._high) for r in self._rngs])
        return (rows if self._batched else rows[0]).astype(np.float32)


def make_policy(policy: Any, **params: Any) -> EvalPolicy:
    """Adapt ``policy`` (see the module docstring) to :class:`EvalPolicy`.

    Raises:
        ConfigError: an unknown baseline name or an object that is none of the above.
    """
    if isinstance(policy, str):
        if policy == "random":
            return RandomPolicy()
        if policy not in BASELINES:
            from controllers import CONTROLLERS

            if policy not in CONTROLLERS:
                raise ConfigError("policy", policy, "one of " + ", ".join(BASELINES))
        return ControllerPolicy(policy, **params)
    from controllers.base import Controller

    if isinstance(policy, Controller):
        return ControllerPolicy(policy)
    if isinstance(policy, EvalPolicy) and not isinstance(policy, type):
        return policy
    if callable(getattr(policy, "predict", None)):
        return SB3Policy(policy, **params)
    if callable(policy):
        return CallablePolicy(policy)
    raise ConfigError("policy", policy, "a baseline name, a Controller, an SB3-style model or "
                      "a callable obs -> action")


def policy_name(policy: Any) -> str:
    """A short label: the baseline name, else the class or function name."""
    if isinstance(policy, str):
        return policy
    inner = getattr(policy, "controller", None) or getattr(policy, "model", None) \
        or getattr(policy, "fn", None) or policy
    return getattr(inner, "__name__", type(inner).__name__)


__all__ = ["BASELINES", "CallablePolicy", "ControllerPolicy", "EvalPolicy",
           "RandomPolicy", "SB3Policy", "as_action", "batchable", "make_policy", "policy_name",
           "vector_chairs"]
