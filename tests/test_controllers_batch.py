"""Batch-first controllers: chair i of a batch gets, to the bit, what it gets alone.

Streams: the observer's linear plant (:class:`controllers.synthetic.LinearPlant`) for chairs of
different masses, heights and motors, with noise, a 1024-count encoder, pushes that saturate
the motors and differ left/right, a slope, NaN/inf dropouts on every channel at different steps
per chair, and a tip-over-like window (large nose-up pitch rate and forward specific force);
plus one stream recorded from the env (its own chair) under the paper controller.
"""

from __future__ import annotations

import numpy as np
import pytest

from controllers import as_policy, make_controller
from controllers.synthetic import LinearPlant, synthetic_chair
from wheelchair_env.env import WheelchairEnv

STEPS = 300
KEYS = ("encoder", "gyro", "accelerometer", "pushrim_torque")
CONFIGS = [
    ("none", {}),
    ("conventional", {}),
    ("paper", {}),
    ("paper", {"mode": "time_varying"}),
    ("paper", {"realisation": "disturbance"}),
    ("paper", {"law": "constant"}),
    ("paper", {"derivative_filter_s": 0.01}),
    ("paper", {"gravity": False}),
    ("paper", {"lateral": False}),
]
#: Which chairs each batch holds (in this order): sizes 1, 3, 5 (odd), 16, not in index order.
BATCHES = [(4,), (2, 0, 7), (9, 3, 1, 12, 0), tuple(np.random.default_rng(1).permutation(16))]


def _plant_stream(chair, dt: float, seed: int) -> dict[str, np.ndarray]:
    """STEPS observations of the linear plant for ``chair`` (module docstring)."""
    plant = LinearPlant(chair, dt, gyro_std=0.005, accel_std=0.05, counts_per_rev=1024,
                        seed=seed)
    rng = np.random.default_rng(100 + seed)
    out = {k: [] for k in KEYS}
    for k in range(STEPS):
        ob = {key: np.array(v, dtype=float) for key, v in plant.observe().items()}
        ob["encoder"] += rng.integers(-1, 2, size=2) * (2 * np.pi / 1024)  # wheels differ
        if (k + seed) % 53 == 0:
            ob["gyro"][1] = np.nan
        if (k + 2 * seed) % 61 == 0:
            ob["encoder"][0] = np.nan
        if (k + 3 * seed) % 67 == 0:
            ob["encoder"][1] = np.inf
        if (k + seed) % 47 == 0:
            ob["accelerometer"][0] = np.nan
        if (k + 5 * seed) % 71 == 0:
            ob["pushrim_torque"][0] = np.nan
        if seed % 2 and 200 <= k < 240:  # tip-over-like: fast nose-up pitch
            ob["gyro"][1] = -2.5
            ob["accelerometer"][0] = 6.0
        for key in KEYS:
            out[key].append(ob[key])
        phase = 2 * np.pi * (k * dt * 4.0 + seed / 16)
        push = (max(0.0, 28.0 * np.sin(phase)), max(0.0, 18.0 * np.sin(phase + 0.4)))
        plant.step(np.zeros(2), push, d_f=-20.0 if k >= STEPS // 2 else 0.0,
                   d_p=5.0 * np.sin(phase))
    return {key: np.array(v) for key, v in out.items()}


@pytest.fixture(scope="module")
def fleet():
    """16 chairs (one the env's own) and one observation stream per chair, at the env's dt."""
    env = WheelchairEnv()
    dt = env.control_dt
    policy = as_policy(make_controller("paper"), env.chair, dt)
    obs, _ = env.reset(seed=0)
    recorded = {k: [] for k in KEYS}
    for _ in range(STEPS):
        obs, *_ = env.step(policy(obs))
        for k in KEYS:
            recorded[k].append(np.array(obs[k], dtype=float))
    env_chair = env.chair
    env.close()
    chairs, streams = [], []
    for i in range(16):
        if i == 5:
            chairs.append(env_chair)
            streams.append({k: np.array(v) for k, v in recorded.items()})
            continue
        chair = synthetic_chair(body_mass_kg=75.0 + 3.0 * i, com_height_m=0.36 + 0.01 * i,
                                peak_motor_torque_nm=30.0 + 2.0 * i,
                                wheel_damping_nms=0.3 + 0.05 * i)
        chairs.append(chair)
        streams.append(_plant_stream(chair, dt, i))
    return chairs, streams, dt


def _record_fields(rec) -> dict[str, np.ndarray]:
    return {name: np.asarray(getattr(rec, name)) for name in rec.__dataclass_fields__}


def _alone(name, params, chair, stream, dt):
    """Torques (STEPS, 2) and records (every 7th step and the last) of one chair alone."""
    ctrl = make_controller(name, chair, dt, **params)
    torques, records = [], {}
    for k in range(STEPS):
        ob = {key: stream[key][k] for key in KEYS}
        torques.append(ctrl.act(ob))
        if k % 7 == 0 or k == STEPS - 1:
            records[k] = _record_fields(ctrl.record)
    return np.array(torques), records


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    """Equal to the bit (NaN equal to NaN), shapes and dtypes' kinds included."""
    if a.dtype.kind in "fc":
        return a.shape == b.shape and np.array_equal(a, b, equal_nan=True)
    return a.shape == b.shape and np.array_equal(a, b)


@pytest.mark.parametrize("name,params", CONFIGS, ids=[f"{n}-{p}" for n, p in CONFIGS])
def test_batched_controller_gives_each_chair_its_numbers_alone_to_the_bit(fleet, name, params):
    """Asserts that for every batch (N = 1, 3, 5, 16, chairs that differ) the torques (N, 2)
    and every record field of chair i equal, with np.array_equal, those of a controller reset
    with chair i alone and fed chair i's observations; and that the batched record holds
    arrays with leading axis N while the unbatched one holds Python numbers."""
    chairs, streams, dt = fleet
    alone = {i: _alone(name, params, chairs[i], streams[i], dt)
             for i in sorted({i for b in BATCHES for i in b})}
    for batch in BATCHES:
        n = len(batch)
        ctrl = make_controller(name, [chairs[i] for i in batch], dt, **params)
        for k in range(STEPS):
            ob = {key: np.stack([streams[i][key][k] for i in batch]) for key in KEYS}
            u = ctrl.act(ob)
            assert u.shape == (n, 2)
            for row, i in enumerate(batch):
                assert np.array_equal(u[row], alone[i][0][k]), (batch, i, k)
            if k not in alone[batch[0]][1]:
                continue
            rec = _record_fields(ctrl.record)
            assert rec["region"].shape == (n,) and rec["missing"].shape == (n, 4)
            assert rec["torque_total"].shape == (n, 2) and rec["alpha"].shape == (n,)
            for row, i in enumerate(batch):
                for field, value in rec.items():
                    assert _same(value[row], alone[i][1][k][field]), (field, batch, i, k)
    # the runs did what the streams were built for: saturation, dropouts, assistance
    torques = np.concatenate([alone[i][0] for i in alone])
    if name != "none":
        assert np.abs(torques).max() > 29.0  # at the motor limit of the weakest chair
    rec = make_controller(name, chairs[0], dt, **params)
    assert isinstance(rec.record.torque_total, tuple)


def test_the_streams_hold_dropouts_on_every_channel_and_saturate_the_paper_controller(fleet):
    """Asserts the synthetic streams do exercise what the bit-for-bit test claims: every
    channel missing at some step, a tip-over-like pitch rate, and the paper controller's
    motors saturated at some step of some chair."""
    chairs, streams, dt = fleet
    s = streams[1]
    assert np.isnan(s["gyro"][:, 1]).any() and np.isnan(s["accelerometer"][:, 0]).any()
    assert np.isnan(s["encoder"][:, 0]).any() and np.isinf(s["encoder"][:, 1]).any()
    assert np.isnan(s["pushrim_torque"][:, 0]).any()
    assert (s["gyro"][:, 1] <= -2.5).any()
    ctrl = make_controller("paper", chairs[1], dt)
    saturated, missing = False, np.zeros(4, dtype=bool)
    for k in range(STEPS):
        ctrl.act({key: s[key][k] for key in KEYS})
        saturated |= ctrl.record.saturated
        missing |= np.array(ctrl.record.missing)
    assert saturated and missing.all()


def test_batched_policy_scales_each_chair_by_its_own_peak_torque(fleet):
    """Asserts as_policy over a sequence of chairs returns (N, 2) float32 actions equal, row by
    row, to each chair's own policy (different peak torques: different scales)."""
    chairs, streams, dt = fleet
    batch = (0, 5, 15)
    many = as_policy(make_controller("paper"), [chairs[i] for i in batch], dt)
    ones = [as_policy(make_controller("paper"), chairs[i], dt) for i in batch]
    for k in range(100):
        a = many({key: np.stack([streams[i][key][k] for i in batch]) for key in KEYS})
        assert a.shape == (3, 2) and a.dtype == np.float32
        assert np.abs(a).max() <= 1.0
        for row, (i, pol) in enumerate(zip(batch, ones, strict=True)):
            assert np.array_equal(a[row], pol({key: streams[i][key][k] for key in KEYS}))


def test_an_observation_of_the_other_kind_is_an_error(fleet):
    """Asserts that an unbatched observation after a batched reset with N = 3, a batched one
    after an unbatched reset, and a batch of the wrong size raise ValueError naming the key."""
    chairs, streams, dt = fleet
    one = {key: streams[0][key][0] for key in KEYS}
    three = {key: np.stack([streams[i][key][0] for i in (0, 1, 2)]) for key in KEYS}
    with pytest.raises(ValueError, match="encoder"):
        make_controller("paper", chairs[:3], dt).act(one)
    with pytest.raises(ValueError, match="encoder"):
        make_controller("paper", chairs[0], dt).act(three)
    with pytest.raises(ValueError, match="N = 2"):
        make_controller("conventional", chairs[:2], dt).act(three)
