"""The compiled step kernel (``wheelchair_env/_step_kernel.c``) against the Python path.

The kernel builds a fault-free step's outputs (sample, tip test, observation, reward, info);
the Python path stays the reference. Every test here runs the same seed and actions through
an env on each path and asks for the same numbers bit for bit, the same keys in the same order,
the same dtypes and shapes.

The kernel is optional at install (``setup.py``: no C compiler, no kernel); these tests skip
where it was not built, unless ``WHEELCHAIR_TESTBED_REQUIRE_KERNEL=1`` (``make test`` sets it,
so CI fails if the build silently fell back).
"""

from __future__ import annotations

import os
import pickle

import numpy as np
import pytest

from wheelchair_env import env as env_module
from wheelchair_env.env import WheelchairEnv
from wheelchair_env.faults import gyro_noise_burst
from wheelchair_env.push import PushStrokes
from wheelchair_env.sensors import SensorConfig
from wheelchair_env.terrain import PRESETS

BUILT = env_module._StepKernel is not None
if not BUILT and os.environ.get("WHEELCHAIR_TESTBED_REQUIRE_KERNEL") == "1":
    raise RuntimeError("the step kernel was not built, and WHEELCHAIR_TESTBED_REQUIRE_KERNEL=1")
pytestmark = pytest.mark.skipif(not BUILT, reason="the step kernel was not built")


def _pair(**kwargs) -> tuple[WheelchairEnv, WheelchairEnv]:
    """(env on the kernel, env on the Python path), same configuration."""
    fast, slow = WheelchairEnv(**kwargs), WheelchairEnv(**kwargs)
    slow.step_kernel_in_use = False
    assert fast.step_kernel_in_use and not slow.step_kernel_in_use
    return fast, slow


def _assert_same_value(a, b, where: str) -> None:
    assert type(a) is type(b), where
    if isinstance(a, np.ndarray):
        assert (a.dtype, a.shape, a.flags.writeable) == (b.dtype, b.shape, b.flags.writeable)
        assert a.tobytes() == b.tobytes(), where  # bit for bit (NaN included)
    elif isinstance(a, float):
        assert np.float64(a).tobytes() == np.float64(b).tobytes(), (where, a, b)
    else:
        assert a == b, where


def _assert_same_outputs(fast_out: tuple, slow_out: tuple, step: int) -> None:
    (fo, fr, ft, fu, fi), (so, sr, st, su, si) = fast_out, slow_out
    assert list(fo) == list(so), step  # keys, in order
    for k in fo:
        _assert_same_value(fo[k], so[k], f"step {step} obs {k}")
    _assert_same_value(fr, sr, f"step {step} reward")
    assert (ft, fu) == (st, su), step
    assert list(fi) == list(si), step
    for k in fi:
        _assert_same_value(fi[k], si[k], f"step {step} info {k}")


def _run_both(fast: WheelchairEnv, slow: WheelchairEnv, steps: int, seed: int,
              actions: np.ndarray | None = None, options=None) -> int:
    """Step both envs with the same actions; returns the steps run (to the episode's end)."""
    for e in (fast, slow):
        e.reset(seed=seed, options=options)
    rng = np.random.default_rng(seed)
    for i in range(steps):
        a = actions[i] if actions is not None else rng.uniform(-1.3, 1.3, 2)  # some clipped
        out_f, out_s = fast.step(a), slow.step(a)
        _assert_same_outputs(out_f, out_s, i)
        if out_f[2] or out_f[3]:
            return i + 1
    return steps


@pytest.mark.parametrize("terrain", PRESETS)
def test_kernel_equals_the_python_path_on_every_terrain_with_all_noise_on(terrain):
    """Asserts bit-identical observations, rewards, episode flags and info on every preset
    over 3 s with noise, bias walk and quantisation on, the default push and random actions
    (a third of them beyond [-1, 1]); the course crosses terrain pieces (the kernel hands
    each crossing to the Python path)."""
    fast, slow = _pair(terrain=terrain)
    assert _run_both(fast, slow, 3000, seed=5) > 100


def test_kernel_equals_the_python_path_with_ideal_sensors_and_a_rolling_start():
    """Asserts bit-identical outputs with ideal sensors (no noise drawn: the kernel gets no
    noise block) from a rolling start turned across a ramp."""
    fast, slow = _pair(terrain="ramp", sensors="ideal")
    options = {"initial_speed_m_s": 1.2, "initial_heading_rad": 0.3}
    assert _run_both(fast, slow, 1500, seed=2, options=options) == 1500


def test_kernel_equals_the_python_path_through_a_tip_over():
    """Asserts bit-identical outputs up to and including the step that tips the chair (tip
    penalty, ``tipped``, ``terminated``): hard strokes with full forward motor torque."""
    push = PushStrokes(peak_torque_nm=120.0, cadence_hz=1.5)
    fast, slow = _pair(terrain="flat", push=push)
    n = _run_both(fast, slow, 4000, seed=1, actions=np.ones((4000, 2)))
    assert n < 4000, "the chair should have tipped"
    assert fast.step(np.zeros(2))[2]  # and stays tipped


def test_kernel_equals_the_python_path_off_the_end_of_the_terrain():
    """Asserts bit-identical outputs when the chair rolls back past the 10 m the terrain
    extends behind the start (slope NaN, ``off_terrain``, truncation), noise on."""
    fast, slow = _pair(terrain="step", push="none")
    back = np.full((6000, 2), -0.08)
    n = _run_both(fast, slow, 6000, seed=0, actions=back, options={"initial_speed_m_s": -3.0})
    assert n < 6000
    last = fast.step(back[0])
    _assert_same_outputs(last, slow.step(back[0]), n)
    assert last[3] and last[4]["off_terrain"]


def test_kernel_follows_a_rider_change_and_a_pickle():
    """Asserts that after set_rider (new θtip and k in the kernel's constants) and after a
    pickle round trip (the kernel is rebuilt on the new MjData) both paths still agree."""
    fast, slow = _pair(terrain="ramp")
    for e in (fast, slow):
        e.set_rider({"mass_kg": 95.0, "com_forward_m": 0.10})
    _run_both(fast, slow, 500, seed=3)
    fast2, slow2 = pickle.loads(pickle.dumps(fast)), pickle.loads(pickle.dumps(slow))
    assert fast2.step_kernel_in_use and not slow2.step_kernel_in_use
    rng = np.random.default_rng(0)
    for i in range(500):
        a = rng.uniform(-1, 1, 2)
        _assert_same_outputs(fast2.step(a), slow2.step(a), i)


def test_faults_take_the_python_path_with_the_same_numbers():
    """Asserts that with a fault schedule (not the kernel's: ``plain_sampling`` is False) an
    env with the kernel gives the Python path's numbers, burst included."""
    sensors = SensorConfig(faults=(gyro_noise_burst(start_s=0.5),))
    fast, slow = _pair(sensors=sensors)
    assert not fast.sensors.plain_sampling
    _run_both(fast, slow, 1000, seed=4)


def test_kernel_refuses_bad_arguments_with_an_error_not_a_crash():
    """Asserts that wrong arrays, indices or arguments raise Python errors."""
    env = WheelchairEnv()
    env.reset(seed=0)
    kernel_type = env_module._StepKernel
    sd, xmat, xpos, vel = env._sensordata, env._frame_xmat, env._frame_xpos, env._root_vel
    good = env._make_kernel()
    args = (0.001, 0.0, 0.0, 0.0, 0.0, None, 0, 0.0, None)
    assert good.step(*args) is None  # no terrain piece yet: the Python path's step
    with pytest.raises(TypeError):
        good.step(*args[:-1])
    with pytest.raises(ValueError, match="noise"):
        good.step(*args[:5], np.zeros((4, 7)), 0, 0.0, (0.0,) * 9)
    with pytest.raises(ValueError, match="noise"):
        good.step(*args[:5], np.zeros((4, 8)), 4, 0.0, (0.0,) * 9)
    with pytest.raises(TypeError, match="piece"):
        good.step(*args[:8], (0.0,) * 3)
    indices = tuple(range(17))
    constants = (0.0,) * 13
    lo, hi = [-1.0] * 10, [1.0] * 10
    with pytest.raises(ValueError, match="frame_xmat"):
        kernel_type(sd, xpos, xpos, vel, indices, constants, lo, hi)
    with pytest.raises(ValueError, match="sensordata"):
        kernel_type(sd.astype(np.float32), xmat, xpos, vel, indices, constants, lo, hi)
    with pytest.raises(ValueError, match="index"):
        kernel_type(sd, xmat, xpos, vel, (sd.size, *indices[1:]), constants, lo, hi)
    with pytest.raises(ValueError, match="indices"):
        kernel_type(sd, xmat, xpos, vel, indices[:-1], constants, lo, hi)
    with pytest.raises(ValueError, match="constants"):
        kernel_type(sd, xmat, xpos, vel, indices, constants[:-1], lo, hi)


def _random_rotation(rng: np.random.Generator) -> np.ndarray:
    q = rng.normal(size=4)
    w, x, y, z = q / np.linalg.norm(q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


@pytest.mark.parametrize("sensors", ["default", "ideal"])
def test_kernel_equals_the_python_path_on_random_states(sensors):
    """Asserts bit-identical outputs of the kernel and the Python path (``_python_outputs``)
    on 3000 random states written into the live MjData views: random frame rotations,
    positions within the terrain piece and velocities; readings from tiny to far past full
    scale (saturation), encoders at ±0.0; each fall contact and each caster contact on or off
    alone; random pushes and actions. Physical or not, both paths must compute the same."""
    env = WheelchairEnv(terrain="ramp", sensors=sensors)
    env.reset(seed=0)
    env.step(np.zeros(2))  # a terrain piece is cached
    ph = env.physics
    d = env.data
    sd = d.sensordata
    rng = np.random.default_rng(11)
    truth = [*range(ph.encoder.start, ph.encoder.stop), *range(ph.gyro.start, ph.gyro.stop),
             *range(ph.accel.start, ph.accel.stop)]
    contacts = [*ph.caster_contact, *ph.fall_contact]
    piece = env._piece
    for i in range(3000):
        d.xmat[ph.frame_id] = _random_rotation(rng).ravel()
        d.xpos[ph.frame_id] = (rng.uniform(max(piece.x0, -5.0), min(piece.x1, 5.0) - 1e-9),
                               rng.normal(), rng.normal())
        d.qvel[ph.root_dof:ph.root_dof + 3] = rng.normal(scale=3.0, size=3)
        scale = 10.0 ** rng.uniform(-3, 3)  # up to far beyond every full scale
        sd[truth] = rng.normal(scale=scale, size=len(truth))
        if i % 7 == 0:
            sd[truth[:2]] = (-0.0, 0.0)
        sd[ph.wheel_speed] = rng.normal(scale=10.0, size=2)
        sd[contacts] = 0.0
        on = contacts[i % len(contacts)]
        sd[on] = rng.uniform(0.5, 2.0) if i % 3 else 0.0  # one contact at a time, or none
        if i % 5 == 0:
            sd[ph.caster_contact] = 1.0  # both casters down
        p0, p1 = rng.normal(scale=20.0, size=2)
        a0, a1 = rng.uniform(-1.0, 1.0, size=2)
        env._action = (a0, a1)
        block, row = env.sensors.noise_slot()
        noise = None if block is None else tuple(block[row].tolist())
        t = (i + 1) * env.control_dt
        before = env._distance
        obs, reward, tipped, info, distance = env._kernel.step(
            t, p0, p1, a0, a1, block, row, before, env._piece_args)
        ref_obs, ref_reward, ref_tipped, ref_info = env._python_outputs(t, p0, p1, noise, None)
        assert env._piece is piece
        _assert_same_outputs((obs, reward, tipped, False, info),
                             (ref_obs, ref_reward, ref_tipped, False, ref_info), i)
        assert distance == env._distance
        env._distance = before  # the next state is drawn from the same start


def test_kernel_outputs_hold_no_extra_references():
    """Asserts that the seven arrays of a kernel step share one buffer that nothing else
    holds (a leaked reference would keep every step's buffer alive)."""
    import sys

    env = WheelchairEnv()
    env.reset(seed=0)
    obs, _, _, _, info = env.step(np.zeros(2))
    arrays = [*obs.values(), info["wheel_speed_rad_s"], info["push_torque_nm"],
              info["motor_torque_nm"]]
    base = arrays[0].base
    assert all(a.base is base for a in arrays) and base.size == 16
    del obs, info
    assert sys.getrefcount(base) == 2 + len(arrays)  # the views, `base`, the call's argument


def test_kernel_follows_a_new_reward_config_and_sensor_suite():
    """Asserts that replacing ``reward_config`` or ``sensors`` (the kernel copies their
    constants) gives the Python path's numbers, and integer weights give float terms."""
    from wheelchair_env.reward import RewardConfig
    from wheelchair_env.sensors import SensorSuite

    fast, slow = _pair(terrain="ramp")
    for e in (fast, slow):
        e.reward_config = RewardConfig(progress_weight=3, effort_weight=0, tip_penalty=7)
        e.sensors = SensorSuite(SensorConfig(encoder_counts_per_rev=16), e.control_dt)
    _run_both(fast, slow, 800, seed=6)
    info = fast.step(np.zeros(2))[4]
    assert type(info["reward_tip"]) is float and type(info["reward_rider_effort"]) is float
    assert np.unique(np.round(fast.step(np.zeros(2))[0]["encoder"] / (2 * np.pi / 16), 9)
                     % 1.0).tolist() == [0.0]  # the new suite's quantisation


def test_kernel_refuses_uninitialised_use_and_keeps_its_state_on_a_failed_reinit():
    """Asserts that a kernel never initialised raises instead of reading NULL, that a
    failed re-initialisation leaves a working kernel as it was, and that byte-swapped or
    misaligned arrays are refused."""
    env = WheelchairEnv()
    env.reset(seed=0)
    env.step(np.zeros(2))
    kernel_type = env_module._StepKernel
    args = (0.002, 0.0, 0.0, 0.0, 0.0, None, 0, env._distance, env._piece_args)
    with pytest.raises(RuntimeError, match="initialised"):
        kernel_type.__new__(kernel_type).step(*args)
    kernel = env._make_kernel()
    before = kernel.step(*args)
    sd, xmat, xpos, vel = env._sensordata, env._frame_xmat, env._frame_xpos, env._root_vel
    indices, constants = tuple(range(17)), (0.0,) * 13
    with pytest.raises(ValueError, match="frame_xmat"):
        kernel.__init__(sd, xpos, xpos, vel, indices, constants, [-1.0] * 10, [1.0] * 10)
    after = kernel.step(*args)
    _assert_same_outputs((*before[:3], False, before[3]), (*after[:3], False, after[3]), 0)
    with pytest.raises(ValueError, match="native-order"):
        kernel_type(sd.astype(">f8"), xmat, xpos, vel, indices, constants, [0.0] * 10,
                    [1.0] * 10)
    raw = np.zeros(8 * 9 + 1, dtype=np.uint8)[1:].view(np.float64)  # misaligned by 1 byte
    with pytest.raises(ValueError, match="aligned"):
        kernel_type(sd, raw, xpos, vel, indices, constants, [0.0] * 10, [1.0] * 10)
