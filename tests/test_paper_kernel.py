"""The compiled step of the paper's controller (``controllers/_paper_kernel.c``) against Python.

The kernel runs :meth:`PaperController.torques` in C on the parts' own state. Every test here
runs a controller on the kernel beside the same controller on the Python path and asks for
the same torques and the same state in every part, bit for bit, after every step; each also
counts the steps the kernel itself ran (a kernel that handed every step back to Python would
pass the comparison trivially).

The kernel is optional at install (``setup.py``); these tests skip where it was not built,
unless ``WHEELCHAIR_TESTBED_REQUIRE_KERNEL=1`` (``make test`` sets it).
"""

from __future__ import annotations

import copy
import dataclasses
import gc
import math
import os
import pickle
import struct
import sys
import weakref
from types import SimpleNamespace

import numpy as np
import pytest

from controllers import assistance as _assistance
from controllers import compiled
from controllers.factory import make_controller
from controllers.gravity import GravityCompensator
from wheelchair_env.env import WheelchairEnv
from wheelchair_env.faults import Dropout, gyro_noise_burst
from wheelchair_env.push import PushStrokes
from wheelchair_env.sensors import SensorConfig

if not compiled.AVAILABLE and os.environ.get("WHEELCHAIR_TESTBED_REQUIRE_KERNEL") == "1":
    raise RuntimeError("the controller kernel was not built, and "
                       "WHEELCHAIR_TESTBED_REQUIRE_KERNEL=1")
pytestmark = pytest.mark.skipif(not compiled.AVAILABLE,
                                reason="the controller kernel was not built")


def _bits(v):
    """A comparable form of a state value: floats by their bits (-0.0 included), every NaN
    alike (which NaN an operation on two NaNs returns depends on the operand order the C
    compiler and CPython's build chose; no finite number depends on it)."""
    if type(v) is float:
        return "nan" if v != v else struct.pack("<d", v)
    if type(v) in (tuple, list):
        return type(v).__name__, tuple(_bits(x) for x in v)
    if v is None or type(v) in (bool, int, str):
        return type(v).__name__, v
    return "object", type(v).__name__  # configuration (filters, params): not stepped state


def _parts(ctrl) -> dict:
    pa = ctrl.assistance
    parts = {"controller": ctrl, "observer": ctrl.observer, "assistance": pa,
             "law": pa.law, "gate_law": ctrl.gate_law, "speed": ctrl.speed}
    parts.update({f"compensator {i}": c for i, c in enumerate(ctrl.compensators)})
    return {k: p for k, p in parts.items() if p is not None}


def _state(ctrl) -> dict:
    """Every attribute of every part (the controller's kernel and its switch left out)."""
    return {name: {k: _bits(v) for k, v in vars(p).items() if k not in ("_kernel", "_use_kernel")}
            for name, p in _parts(ctrl).items()}


def _assert_same(fast, slow, where) -> None:
    sf, ss = _state(fast), _state(slow)
    for name in ss:
        for key in ss[name]:
            assert sf[name][key] == ss[name][key], (where, name, key)
        assert list(sf[name]) == list(ss[name]), (where, name)
    assert _bits(dataclasses.astuple(fast.record)) == _bits(dataclasses.astuple(slow.record)), \
        where


class _Counting:
    """Wraps a kernel and counts the steps it ran itself (not handed back)."""

    def __init__(self, kernel) -> None:
        self.kernel, self.calls, self.ran = kernel, 0, 0

    def __call__(self, observation):
        self.calls += 1
        out = self.kernel(observation)
        self.ran += out is not None
        return out


def _pair(name: str, chair, dt: float, **params):
    """(controller on the kernel with a counter, the same on the Python path), both reset."""
    fast = make_controller(name, chair, dt, **params)
    slow = make_controller(name, chair, dt, **params)
    slow.kernel_in_use = False
    assert fast.kernel_in_use and not slow.kernel_in_use
    counter = fast._kernel = _Counting(fast._kernel)
    return fast, slow, counter


def _closed_loop(name: str, steps: int, seed: int = 0, options=None, params=None,
                 **env_kwargs) -> tuple[_Counting, dict]:
    """Run the env with the kernel's controller in the loop and the Python one beside it,
    comparing torques and state after every step. Returns the counter and a tally of the
    branches the Python controller took (from its record and its parts)."""
    env = WheelchairEnv(**env_kwargs)
    fast, slow, counter = _pair(name, env.chair, env.control_dt, **(params or {}))
    peak = env.chair.peak_motor_torque_nm
    obs, _ = env.reset(seed=seed, options=options)
    tally = dict.fromkeys(("saturated", "gate", "speed_taper", "speed_zero", "gravity_clamp",
                           "lateral_clamp"), 0)
    for i in range(steps):
        tf, ts = fast.torques(obs), slow.torques(obs)
        assert _bits(tf) == _bits(ts), i
        _assert_same(fast, slow, i)
        rec = slow.record
        tally["saturated"] += rec.saturated
        tally["gate"] += min(rec.gate) < 1.0
        tally["speed_taper"] += 0.0 < rec.speed_factor < 1.0
        tally["speed_zero"] += rec.speed_factor == 0.0
        for c in slow.compensators:
            if isinstance(c, GravityCompensator):
                tally["gravity_clamp"] += abs(c._u) == c._limit
            else:
                tally["lateral_clamp"] += abs(c._u) == c._peak
        obs, _, term, trunc, _ = env.step(np.array(ts) / peak)
        if term or trunc:
            break
    env.close()
    return counter, tally


STRONG = {"push": PushStrokes(peak_torque_nm=30.0)}


@pytest.mark.parametrize(("name", "params", "env_kwargs", "options"), [
    ("paper", {}, {"terrain": "flat"}, None),
    ("paper", {}, {"terrain": "ramp", **STRONG}, None),
    ("paper", {}, {"terrain": "step", **STRONG, "control_hz": 500.0}, None),
    ("paper", {}, {"terrain": "cross_slope"}, None),
    ("paper", {}, {"terrain": "ramp", "terrain_params": {"angle_deg": -4.8}},
     {"initial_speed_m_s": 1.0}),
    ("paper", {"law": "constant", "beta": 0.5}, {"terrain": "ramp", **STRONG}, None),
    ("paper", {"stiffness_nm_rad": 20.0, "derivative_filter_s": 0.01,
               "encoder_form": "paper"}, {"terrain": "ramp", "push": None}, None),
    ("paper", {"anti_windup": False, "gate_compensators": False, "monotone_fade": False},
     {"terrain": "step", **STRONG}, None),
    ("paper", {"speed_limit": False, "lateral": False}, {"terrain": "course"}, None),
    ("paper", {"gravity": False}, {"terrain": "cross_slope", **STRONG}, None),
    ("conventional", {}, {"terrain": "flat"}, None),
    ("conventional", {"alpha": 2.0}, {"terrain": "ramp", **STRONG}, None),
    ("none", {}, {"terrain": "ramp"}, None),
    ("conventional", {}, {"terrain": "flat", "sensors": SensorConfig(faults=(
        Dropout("encoder", 0.3, end_s=0.35, index=0),))}, {"initial_speed_m_s": 1.0}),
])
def test_closed_loop_is_the_python_path_bit_for_bit(name, params, env_kwargs, options):
    """Asserts the same torques and the same state in every part after every step of a 2.5 s
    closed loop, for each named controller and set-ups that reach saturation (30 N·m strokes),
    the speed taper (descent, flat with α = 3), the anti-windup (the curb), the gate (lifts),
    Kd and the derivative filter, the constant-α gate law, and the encoder speed source; and
    that the kernel ran all but the steps it must hand back (the first: the observer starts)."""
    counter, _ = _closed_loop(name, 2500, params=params, options=options, **env_kwargs)
    assert counter.calls > 100
    dropped = 50 if "sensors" in env_kwargs else 0  # the encoder dropout's NaN steps
    assert counter.ran >= counter.calls - 1 - dropped, (counter.ran, counter.calls)


def test_the_runs_reach_the_branches_the_kernel_writes_out():
    """Asserts that the closed loops above are not all on the easy path: over the strong-push
    ramp, the curb and the flat run the Python controller saturated the motors, gated the
    compensation, tapered and cut the assistance at the speed limit and clamped the gravity
    compensation (so each of those branches was compared bit for bit)."""
    total: dict[str, int] = {}
    for kwargs, params, options in (
            ({"terrain": "ramp", **STRONG}, {}, None),
            ({"terrain": "step", **STRONG, "control_hz": 500.0}, {}, None),
            ({"terrain": "flat"}, {}, {"initial_speed_m_s": 1.6}),
    ):
        counter, tally = _closed_loop("paper", 2500, params=params, options=options, **kwargs)
        assert counter.ran >= counter.calls - 1
        for k, v in tally.items():
            total[k] = total.get(k, 0) + v
    for k in ("saturated", "gate", "speed_taper", "speed_zero", "gravity_clamp"):
        assert total[k] > 0, (k, total)


def test_faults_hand_steps_back_and_resume():
    """Asserts that a dropout (NaN gyro and encoder for 0.2 s) and the gyro noise burst give the
    Python path's numbers: the kernel hands back the NaN steps (the missing-channel rules run
    in Python) and runs the others, from the state those steps left."""
    faults = (gyro_noise_burst(start_s=0.3), Dropout("gyro", 0.5, end_s=0.7),
              Dropout("encoder", 1.0, end_s=1.1, index=0), Dropout("pushrim_torque", 1.3,
                                                                   end_s=1.35))
    counter, _ = _closed_loop("paper", 2000, terrain="ramp", sensors=SensorConfig(faults=faults),
                              **STRONG)
    handed_back = counter.calls - counter.ran
    assert 340 <= handed_back <= 360, handed_back  # 200 + 100 + 50 NaN steps (+ the first)
    assert counter.ran > 1500


def _random_state(ctrl, rng) -> None:
    """Write random state into every part (wide ranges: saturation, clamps, NaN estimates)."""
    o = ctrl.observer
    for k in ("omega_p", "omega_f", "theta_p", "theta_f", "d_p", "d_f", "omega_diff",
              "theta_diff", "d_diff"):
        setattr(o, k, float(rng.normal(0.0, rng.choice([0.01, 0.3, 3.0]))))
    o.theta_p = float(rng.uniform(-0.3, 0.6))  # both sides of θtip
    if rng.random() < 0.03:
        setattr(o, rng.choice(["omega_p", "omega_f", "theta_f", "omega_diff"]), math.nan)
    pa = ctrl.assistance
    for k in ("_yl", "_yr", "_tl", "_tr"):
        setattr(pa, k, float(rng.normal(0.0, 30.0)))
    for c in ctrl.compensators:
        for k, v in vars(c).items():
            if type(v) is float and k.startswith(("_wn", "_thn", "_e_", "_r_prev", "_u", "_w_hat",
                                                  "_k_term", "_d_term", "_d_before",
                                                  "_th_hat")):
                setattr(c, k, float(rng.normal(0.0, rng.choice([0.1, 2.0, 50.0]))))
    ctrl._prev = (float(rng.normal(0.0, 30.0)), float(rng.normal(0.0, 30.0)))


def _random_observation(rng) -> dict:
    return {"encoder": rng.normal(0.0, 5.0, 2), "gyro": rng.normal(0.0, 1.0, 3),
            "accelerometer": rng.normal(0.0, 3.0, 3),
            "pushrim_torque": rng.normal(0.0, 25.0, 2) * (rng.random() < 0.8)}


@pytest.mark.parametrize("params", [{}, {"law": "constant"}, {"stiffness_nm_rad": 50.0,
                                                              "derivative_filter_s": 0.02},
                                    {"anti_windup": False}])
def test_random_states_match(params):
    """Asserts the same torques and state as the Python path from 1500 random states and
    observations each (both sides of the balance point, estimates up to tens of rad/s,
    nominal models far from the estimates, NaN estimates), which reach every clamp and limit
    more often than any run."""
    env = WheelchairEnv()
    base = make_controller("paper", env.chair, env.control_dt, **params)
    base.torques(_random_observation(np.random.default_rng(0)))  # started
    rng = np.random.default_rng(1)
    ran = 0
    for i in range(1500):
        _random_state(base, rng)
        fast, slow = copy.deepcopy(base), copy.deepcopy(base)
        slow.kernel_in_use = False
        assert fast.kernel_in_use
        obs = _random_observation(rng)
        before = _state(fast)
        out = fast._kernel(obs)
        if out is None:  # handed back: nothing written
            assert _state(fast) == before, i
            out = fast.torques(obs)
        else:
            ran += 1
        assert _bits(out) == _bits(slow.torques(obs)), i
        _assert_same(fast, slow, i)
    assert ran > 1400


def test_hands_back_unusual_steps_without_writing():
    """Asserts that the kernel returns None and changes nothing for: a NaN or inf reading,
    a float32 or wrongly shaped vector, a Mapping that is not a dict, a state value that is
    not a float, a part reset on its own (other constants), and a method replaced on a part
    after the kernel was built; and that the controller then takes the Python path."""
    env = WheelchairEnv()
    ctrl = make_controller("paper", env.chair, env.control_dt)
    obs, _ = env.reset(seed=0)
    ctrl.torques(obs)
    kernel = ctrl._kernel
    good = {k: np.array(v, dtype=float) for k, v in obs.items()}
    assert kernel(good) is not None

    def unchanged(o) -> None:
        before = _state(ctrl)
        assert kernel(o) is None
        assert _state(ctrl) == before

    for key, index, value in (("gyro", 1, math.nan), ("encoder", 0, math.inf),
                              ("accelerometer", 0, -math.inf), ("pushrim_torque", 1, math.nan)):
        bad = {k: v.copy() for k, v in good.items()}
        bad[key][index] = value
        unchanged(bad)
    unchanged({**good, "gyro": good["gyro"].astype(np.float32)})
    unchanged({**good, "encoder": good["encoder"][:1]})

    class Obs(dict):
        pass

    unchanged(Obs(good))
    ctrl.assistance._yl = 1  # an int: the Python path's arithmetic, not the kernel's
    unchanged(good)
    ctrl.assistance._yl = 0.0
    assert kernel(good) is not None
    ctrl.compensators[0].reset(env.chair, 0.002)  # a part reset alone: other constants
    unchanged(good)
    ctrl.reset(env.chair, env.control_dt)
    ctrl.torques(good)
    kernel = ctrl._kernel
    assert kernel(good) is not None
    calls = []
    grav = ctrl.compensators[0]
    original = grav.torque
    grav.torque = lambda *a: calls.append(1) or original(*a)  # replaced on the instance
    unchanged(good)
    ctrl.torques(good)
    assert calls == [1]  # the Python path ran it


def test_set_ups_it_does_not_cover_run_the_python_path():
    """Asserts that the time-varying filter, the disturbance form, a compensator or method
    replaced before the reset and an int constant build no kernel (kernel_in_use False, the
    reason given when it is asked for) while the default paper controller builds one."""
    env = WheelchairEnv()
    chair, dt = env.chair, env.control_dt
    assert make_controller("paper", chair, dt).kernel_in_use
    for params, reason in (({"mode": "time_varying"}, "time-varying"),
                           ({"realisation": "disturbance"}, "disturbance form"),
                           ({"law": "constant", "alpha_max": 2}, "not a float")):
        ctrl = make_controller("paper", chair, dt, **params)
        assert not ctrl.kernel_in_use
        with pytest.raises(RuntimeError, match=reason):
            ctrl.kernel_in_use = True
    ctrl = make_controller("paper")
    ctrl.compensators[0].torque = ctrl.compensators[0].torque
    ctrl.reset(chair, dt)
    assert not ctrl.kernel_in_use
    assert "own torque" in compiled.unsupported(ctrl)
    with pytest.raises(Exception, match="kernel_in_use"):
        ctrl.kernel_in_use = "yes"


def test_gate_setting_pickle_and_copies_keep_the_numbers():
    """Asserts that switching gate_compensators between steps, pickling mid-run and deep
    copies keep the kernel's numbers equal to the Python path's, with the kernel running."""
    env = WheelchairEnv(terrain="ramp", **STRONG)
    fast, slow, counter = _pair("paper", env.chair, env.control_dt)
    peak = env.chair.peak_motor_torque_nm
    obs, _ = env.reset(seed=2)
    for i in range(1500):
        if i in (300, 700):
            fast.gate_compensators = slow.gate_compensators = not slow.gate_compensators
            counter = fast._kernel = _Counting(fast._kernel)
        if i == 1000:
            fast = pickle.loads(pickle.dumps(fast))
            assert fast.kernel_in_use
            counter = fast._kernel = _Counting(fast._kernel)
        t = fast.torques(obs)
        assert _bits(t) == _bits(slow.torques(obs)), i
        _assert_same(fast, slow, i)
        obs, *_ = env.step(np.array(t) / peak)
    assert counter.ran == counter.calls == 500


def test_no_leaks():
    """Asserts that a controller with its kernel is freed (the kernel holds the controller's
    dict, which holds the kernel: a cycle the collector must see) and that 5000 steps leave
    the allocated block count where it was (no reference leaked per step)."""
    env = WheelchairEnv()
    obs, _ = env.reset(seed=0)
    ctrl = make_controller("paper", env.chair, env.control_dt)
    ref = weakref.ref(ctrl)
    for _ in range(10):
        ctrl.torques(obs)
    del ctrl
    gc.collect()
    assert ref() is None
    _assert_no_block_growth(make_controller("paper", env.chair, env.control_dt), obs)


def _assert_no_block_growth(ctrl, obs) -> None:
    """Assert that 5000 steps after 1000 warm-up steps leave the allocated block count within
    50 of where it was (a reference leaked per step would add thousands)."""
    torques = ctrl.torques
    for _ in range(1000):
        torques(obs)
    gc.collect()
    blocks = sys.getallocatedblocks()
    for _ in range(5000):
        torques(obs)
    gc.collect()
    assert sys.getallocatedblocks() - blocks < 50


def _assembled(kind: str, chair, dt):
    """Set-ups the factory does not make: the α law without an observer (no assistance, the
    law's safety 0) and the encoder speed source beside the observer."""
    from controllers.assistance import (
        AssistSpeedLimit,
        ConstantRatio,
        PhasePlaneRatio,
        PowerAssist,
    )
    from controllers.composed import PaperController
    from controllers.lateral import LateralCompensator
    from controllers.observer import KalmanObserver
    from controllers.speed import EncoderSpeed

    if kind == "law without observer":
        ctrl = PaperController(None, PowerAssist(PhasePlaneRatio(), speed_limit=AssistSpeedLimit()))
    elif kind == "encoder speed with observer":
        ctrl = PaperController(KalmanObserver(), PowerAssist(PhasePlaneRatio(),
                                                             speed_limit=AssistSpeedLimit()),
                               [GravityCompensator(), LateralCompensator()],
                               speed=EncoderSpeed())
    else:  # lateral first, then gravity; constant α = 0
        ctrl = PaperController(KalmanObserver(), PowerAssist(ConstantRatio(0.0)),
                               [LateralCompensator(), GravityCompensator()])
    ctrl.reset(chair, dt)
    return ctrl


@pytest.mark.parametrize("kind", ["law without observer", "encoder speed with observer",
                                  "lateral first, constant zero"])
def test_assembled_set_ups_match(kind):
    """Asserts bit-for-bit agreement, with the kernel running, for controllers assembled by
    hand: the α law without an observer, the encoder speed source beside the observer (with
    an encoder dropout, so the speed is differenced over several periods), and the
    compensators in the other order with a constant α of 0."""
    faults = (Dropout("encoder", 0.4, end_s=0.45),)
    env = WheelchairEnv(terrain="ramp", sensors=SensorConfig(faults=faults), **STRONG)
    fast, slow = (_assembled(kind, env.chair, env.control_dt) for _ in range(2))
    slow.kernel_in_use = False
    assert fast.kernel_in_use
    counter = fast._kernel = _Counting(fast._kernel)
    peak = env.chair.peak_motor_torque_nm
    obs, _ = env.reset(seed=3, options={"initial_speed_m_s": 0.8})
    for i in range(1500):
        t = fast.torques(obs)
        assert _bits(t) == _bits(slow.torques(obs)), i
        _assert_same(fast, slow, i)
        obs, *_ = env.step(np.array(t) / peak)
    assert counter.ran >= counter.calls - 51


def test_random_states_conventional():
    """Asserts agreement from 1500 random states of the conventional unit, its encoder speed
    source included (periods since the last valid reading 1-5, a first reading, any speed)."""
    env = WheelchairEnv()
    base = make_controller("conventional", env.chair, env.control_dt)
    rng = np.random.default_rng(4)
    ran = 0
    for i in range(1500):
        pa, sp = base.assistance, base.speed
        for k in ("_yl", "_yr", "_tl", "_tr"):
            setattr(pa, k, float(rng.normal(0.0, 30.0)))
        sp._periods = int(rng.integers(1, 6))
        sp._theta_prev = math.nan if rng.random() < 0.1 else float(rng.normal(0.0, 5.0))
        sp._w = float(rng.normal(0.0, 8.0))
        fast, slow = copy.deepcopy(base), copy.deepcopy(base)
        slow.kernel_in_use = False
        obs = _random_observation(rng)
        out = fast._kernel(obs)
        ran += out is not None
        if out is None:
            out = fast.torques(obs)
        assert _bits(out) == _bits(slow.torques(obs)), i
        _assert_same(fast, slow, i)
    assert ran == 1500


def _set(obj, name, value):
    setattr(obj, name, value)


def _changes():
    """(label, change(ctrl, chair)) of settings changed between steps, each of which the
    Python path follows at once."""
    from controllers.assistance import AssistSpeedLimit, PowerAssist
    from controllers.gravity import GravityParams

    return [
        ("lateral anti-windup off", lambda c, ch: _set(c.compensators[1], "anti_windup", False)),
        ("gravity params replaced", lambda c, ch: _set(
            c.compensators[0], "params", GravityParams(anti_windup=False))),
        ("speed limit replaced", lambda c, ch: _set(
            c.assistance, "speed_limit", AssistSpeedLimit(0.1, 0.2))),
        ("observer reset alone at 2 kHz", lambda c, ch: c.observer.reset(ch, 0.0005)),
        ("gravity reset alone", lambda c, ch: c.compensators[0].reset(ch, 0.0005)),
        ("law reset with a lower θtip", lambda c, ch: c.assistance.law.reset(
            SimpleNamespace(theta_tip_rad=ch.theta_tip_rad - 0.1))),
        ("assistance __dict__ replaced", lambda c, ch: _set(
            c.assistance, "__dict__", dict(vars(c.assistance)))),
        ("instance attribute added", lambda c, ch: _set(c.observer, "note", 1)),
        ("class method replaced", lambda c, ch: _set(
            PowerAssist, "torque", _halved(PowerAssist.torque))),
        ("module function replaced", lambda c, ch: _set(
            _assistance, "alpha_law", lambda phi, w, a_max, beta: 0.5 * a_max)),
        ("function code replaced in place", lambda c, ch: _set(
            _assistance.alpha_law, "__code__", (lambda phi, w, a_max, beta: 0.5 * a_max).__code__)),
        ("__class__ of a part assigned", lambda c, ch: _set(c.assistance, "__class__",
                                                            _HalfAssist)),
    ]


def _make_half_assist():
    from controllers.assistance import PowerAssist

    class HalfAssist(PowerAssist):
        def torque(self, *args, **kwargs):
            left, right = super().torque(*args, **kwargs)
            return 0.5 * left, 0.5 * right

    return HalfAssist


_HalfAssist = _make_half_assist()


def _halved(torque):
    def patched(self, *args, **kwargs):
        left, right = torque(self, *args, **kwargs)
        return 0.5 * left, 0.5 * right
    return patched


@pytest.mark.parametrize("index", range(12))
def test_changes_between_steps_hand_back(index, monkeypatch):
    """Asserts that after a setting is changed between steps (a part's attribute, a part reset
    on its own, its __dict__ or __class__ replaced, a method replaced on the class, a module
    function of the Python path replaced, or its code replaced in place) the kernel runs no
    further step and both controllers go on giving the same numbers."""
    from controllers.assistance import PowerAssist

    label, change = _changes()[index]
    monkeypatch.setattr(PowerAssist, "torque", PowerAssist.torque)  # undone after the test
    monkeypatch.setattr(_assistance, "alpha_law", _assistance.alpha_law)
    monkeypatch.setattr(_assistance.alpha_law, "__code__", _assistance.alpha_law.__code__)
    env = WheelchairEnv(terrain="ramp", **STRONG)
    chair = env.chair
    fast, slow, counter = _pair("paper", chair, env.control_dt)
    peak = chair.peak_motor_torque_nm
    obs, _ = env.reset(seed=5)
    for i in range(1200):
        if i == 600:
            ran = counter.ran
            assert ran == 599
            for c in (fast, slow):
                change(c, chair)
        t = fast.torques(obs)
        assert _bits(t) == _bits(slow.torques(obs)), (label, i)
        if i < 600 or "class" not in label:
            _assert_same(fast, slow, (label, i))
        obs, *_ = env.step(np.array(t) / peak)
    assert counter.ran == ran, label


def test_patched_functions_and_shared_parts_build_no_kernel(monkeypatch):
    """Asserts that a module function of the Python path replaced before the reset, and one
    compensator given twice, leave the kernel off (the reason is given)."""
    from controllers import assistance
    from controllers.assistance import PhasePlaneRatio, PowerAssist
    from controllers.composed import PaperController
    from controllers.observer import KalmanObserver

    env = WheelchairEnv()
    monkeypatch.setattr(assistance, "alpha_law", lambda *a: 0.0)
    ctrl = make_controller("paper", env.chair, env.control_dt)
    assert not ctrl.kernel_in_use
    assert "alpha_law was replaced" in compiled.unsupported(ctrl)
    monkeypatch.undo()
    g = GravityCompensator()
    ctrl = PaperController(KalmanObserver(), PowerAssist(PhasePlaneRatio()), [g, g])
    ctrl.reset(env.chair, env.control_dt)
    assert not ctrl.kernel_in_use
    assert "two parts" in compiled.unsupported(ctrl)


def test_observation_layouts():
    """Asserts that strided and reversed float64 vectors are read as the Python path reads
    them (the kernel runs), and that byte-swapped, misaligned, 2-d, masked or integer ones
    are handed back."""
    env = WheelchairEnv()
    obs, _ = env.reset(seed=0)
    fast, slow, counter = _pair("paper", env.chair, env.control_dt)
    for c in (fast, slow):
        c.torques(obs)
    good = {k: np.array(v, dtype=float) for k, v in obs.items()}
    strided = {k: np.repeat(v, 2)[::2] for k, v in good.items()}
    reversed_ = {k: v[::-1].copy()[::-1] for k, v in good.items()}
    for o in (strided, reversed_):
        assert not o["gyro"].flags.c_contiguous or o is reversed_
        before = counter.ran
        assert _bits(fast.torques(o)) == _bits(slow.torques(o))
        _assert_same(fast, slow, "layout")
        assert counter.ran == before + 1
    raw = np.zeros(3 * 8 + 1, dtype=np.uint8)
    misaligned = np.frombuffer(raw.data, dtype=float, count=3, offset=1)
    misaligned[:] = good["gyro"]
    for key, bad in (("gyro", good["gyro"].astype(">f8")), ("gyro", misaligned),
                     ("encoder", good["encoder"].reshape(1, 2)),
                     ("pushrim_torque", np.ma.masked_array(good["pushrim_torque"])),
                     ("encoder", np.array([1, 2]))):
        o = {**good, key: bad}
        before = counter.ran
        assert counter.kernel(o) is None, key
        assert counter.ran == before


def test_kernel_arguments_and_failed_rebuild():
    """Asserts clear errors for a kernel never initialised, keyword arguments and a bad
    configuration, and that a failed re-initialisation leaves the kernel as it was."""
    env = WheelchairEnv()
    obs, _ = env.reset(seed=0)
    ctrl = make_controller("paper", env.chair, env.control_dt)
    ctrl.torques(obs)
    kernel = ctrl._kernel
    with pytest.raises(RuntimeError, match="never initialised"):
        compiled.PaperKernel.__new__(compiled.PaperKernel)(obs)
    with pytest.raises(TypeError):
        kernel(observation=obs)
    parts, watched, types, cfg = compiled._configuration(ctrl)
    functions = compiled._functions()
    state = _state(ctrl)
    expected = copy.deepcopy(ctrl).torques(obs)
    for bad_cfg, error in (({k: v for k, v in cfg.items() if k != "lag"}, KeyError),
                           ({**cfg, "peak": 1}, TypeError),
                           ({**cfg, "mean_gain": cfg["mean_gain"][:3]}, ValueError),
                           ({**cfg, "n_comp": 3}, ValueError)):
        with pytest.raises(error):
            kernel.__init__(parts, watched, types, functions, bad_cfg, math.nan, 7)
    with pytest.raises(ValueError, match="not reset"):  # a part without its state entries
        kernel.__init__((*parts[:2], object.__new__(type(parts[2])), *parts[3:]), watched,
                        types, functions, cfg, math.nan, 7)
    with pytest.raises(TypeError, match="pairs"):
        kernel.__init__(parts, watched, (1,), functions, cfg, math.nan, 7)
    with pytest.raises(TypeError, match="must be dict"):  # not a (dict, str, object) triple
        kernel.__init__(parts, watched, types, ((1, 2, 3),), cfg, math.nan, 7)
    with pytest.raises(TypeError):
        kernel.__init__(parts, watched, types, functions, cfg, math.nan, 7, extra=1)
    assert _state(ctrl) == state
    assert _bits(kernel(obs)) == _bits(expected)


@pytest.mark.parametrize("name", ["conventional", "none"])
def test_no_leaks_other_controllers(name):
    """Asserts 5000 steps of the conventional and the no-assistance controllers leave the
    allocated block count where it was."""
    env = WheelchairEnv()
    obs, _ = env.reset(seed=0)
    _assert_no_block_growth(make_controller(name, env.chair, env.control_dt), obs)


def test_switch_before_reset_and_old_pickles():
    """Asserts that kernel_in_use set before the first reset takes effect there (False: no
    kernel built; True: no error, built at reset), and that a controller pickled before
    gate_compensators became a property (its flag under that name, no kernel entries) loads
    with its flag and a kernel."""
    from controllers.composed import PaperController

    env = WheelchairEnv()
    off = make_controller("paper")
    off.kernel_in_use = False
    off.reset(env.chair, env.control_dt)
    assert not off.kernel_in_use
    on = make_controller("paper")
    on.kernel_in_use = True
    on.reset(env.chair, env.control_dt)
    assert on.kernel_in_use
    state = on.__getstate__()
    state["gate_compensators"] = False
    for key in ("_gate", "_kernel", "_use_kernel"):
        del state[key]
    old = PaperController.__new__(PaperController)
    old.__setstate__(state)
    assert old.gate_compensators is False and old.kernel_in_use


def test_more_set_ups_the_kernel_refuses_or_hands_back():
    """Asserts that compensators replaced after construction (the hooks are the old ones'),
    two parts sharing one __dict__ and a frozen constant ratio changed behind its back build
    no kernel or hand back, and that an observation with a key that is not a str is handed
    back before anything is read (its __eq__ could change the parts)."""
    from controllers.composed import PaperController
    from controllers.lateral import LateralCompensator

    env = WheelchairEnv()
    chair, dt = env.chair, env.control_dt
    obs, _ = env.reset(seed=0)
    ctrl = make_controller("paper")
    ctrl.compensators = (GravityCompensator(), LateralCompensator())
    ctrl.reset(chair, dt)
    assert "hooks" in compiled.unsupported(ctrl)
    a, b = GravityCompensator(), GravityCompensator()
    b.__dict__ = a.__dict__
    ctrl = PaperController(make_controller("paper").observer,
                           make_controller("paper").assistance, [a, b])
    ctrl.reset(chair, dt)
    assert "two parts" in compiled.unsupported(ctrl)
    fast, slow, counter = _pair("conventional", chair, dt)
    for c in (fast, slow):
        c.torques(obs)
        object.__setattr__(c.assistance.law, "alpha", 1.0)
    assert _bits(fast.torques(obs)) == _bits(slow.torques(obs))
    assert counter.ran == 1  # the first step only: the changed ratio was seen
    fast, slow, counter = _pair("paper", chair, dt)
    for c in (fast, slow):
        c.torques(obs)

    class Key:
        def __hash__(self):
            return hash("gyro")

        def __eq__(self, other):
            return False

    assert counter.kernel({**obs, Key(): 0}) is None


def test_a_first_pickle_does_not_stop_the_kernel():
    """Asserts that the first pickle of a part's class (pickle caches __slotnames__ in the
    class, which gives the class a new version tag) leaves the kernel running: the new tag is
    adopted because the methods are unchanged."""
    from controllers.assistance import PowerAssist

    env = WheelchairEnv()
    obs, _ = env.reset(seed=0)
    fast, slow, counter = _pair("paper", env.chair, env.control_dt)
    for c in (fast, slow):
        c.torques(obs)
    if "__slotnames__" in vars(PowerAssist):
        del PowerAssist.__slotnames__  # as in a fresh process (a class change: a new tag)
    pickle.dumps(fast.assistance)  # caches it again: another new tag
    assert "__slotnames__" in vars(PowerAssist)
    before = counter.ran
    for _ in range(3):
        assert _bits(fast.torques(obs)) == _bits(slow.torques(obs))
    assert counter.ran == before + 3


def test_freed_without_the_collector_and_a_kernel_outliving_it():
    """Asserts that a controller with its kernel is freed by reference counting alone (the
    kernel only borrows the controller: no cycle) and that calling a kernel whose controller
    is gone raises RuntimeError."""
    env = WheelchairEnv()
    obs, _ = env.reset(seed=0)
    gc.disable()
    try:
        ctrl = make_controller("paper", env.chair, env.control_dt)
        ctrl.torques(obs)
        kernel, ref = ctrl._kernel, weakref.ref(ctrl)
        del ctrl
        assert ref() is None
    finally:
        gc.enable()
    with pytest.raises(RuntimeError, match="gone"):
        kernel(obs)


def test_class_changes_that_keep_the_methods_are_checked(monkeypatch):
    """Asserts that a class change the tag check lets through only when harmless is caught:
    a property added over an instance entry the Python path reads (it wins over the instance
    dict) and a descriptor put over a method that gives the original when looked up on the
    class; both hand back (the new tag is not adopted)."""
    from controllers.assistance import PowerAssist
    from controllers.composed import PaperController

    env = WheelchairEnv()
    obs, _ = env.reset(seed=0)
    fast, slow, counter = _pair("paper", env.chair, env.control_dt)
    for c in (fast, slow):
        c.torques(obs)
    monkeypatch.setattr(PaperController, "_peak", property(lambda self: 0.5), raising=False)
    assert _bits(fast.torques(obs)) == _bits(slow.torques(obs))
    assert counter.ran == 0
    monkeypatch.undo()
    fast, slow, counter = _pair("paper", env.chair, env.control_dt)
    for c in (fast, slow):
        c.torques(obs)
    original = PowerAssist.torque

    class Sneaky:
        def __get__(self, obj, cls=None):
            if obj is None:
                return original
            return lambda *a, **k: (0.0, 0.0)

    monkeypatch.setattr(PowerAssist, "torque", Sneaky())
    assert _bits(fast.torques(obs)) == _bits(slow.torques(obs))
    assert counter.ran == 0


def test_a_finalizer_in_the_state_cannot_crash_the_step():
    """Asserts that a state value whose __del__ replaces the controller's __dict__ (run when
    the step replaces the value) does not crash the step or a collection after it: the old
    values are released only once the step is done, and the next step hands back."""
    env = WheelchairEnv()
    obs, _ = env.reset(seed=0)
    ctrl = make_controller("paper", env.chair, env.control_dt)
    ctrl.torques(obs)
    counter = ctrl._kernel = _Counting(ctrl._kernel)

    class Evil:
        def __del__(self):
            ctrl.__dict__ = dict(ctrl.__dict__)

    ctrl._v = Evil()
    ctrl.torques(obs)  # runs (the value is replaced), then Evil's __del__
    assert counter.ran == 1
    ctrl.torques(obs)  # the dict was replaced: handed back
    assert counter.ran == 1
    gc.collect()
