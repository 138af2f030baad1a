"""Tests of wheelchair_env.sensors and wheelchair_env.faults (statistics checked against the
configured distributions, tolerances from the sampling distribution of each estimator)."""

from __future__ import annotations

import dataclasses
import math
import pickle

import numpy as np
import pytest

from wheelchair_core.errors import ConfigError
from wheelchair_env.faults import (
    CHANNEL_SIZES,
    BiasStep,
    Dropout,
    NoiseBurst,
    Stuck,
    gyro_noise_burst,
)
from wheelchair_env.sensors import (
    CHANNEL_SLICES,
    NOISE_BLOCK,
    SensorBatch,
    SensorConfig,
    SensorSuite,
    TrueSignals,
    make_sensor_config,
    observation_bounds,
)

DT = 1e-3  # control period of the env, s
G = 9.81
#: Tolerances on estimated statistics are this many standard errors of the estimator: a correct
#: implementation fails with probability < 1e-6 per check, a wrong scale by >2 % is caught.
N_SIGMA = 5.0


def truth(enc=(0.0, 0.0), gyro=(0.0, 0.0, 0.0), acc=(0.0, 0.0, G), tq=(0.0, 0.0)) -> TrueSignals:
    return TrueSignals(np.array(enc, float), np.array(gyro, float), np.array(acc, float),
                       np.array(tq, float))


def suite(config: SensorConfig, seed: int = 0, dt: float = DT) -> SensorSuite:
    s = SensorSuite(config, dt)
    s.reset(np.random.default_rng(seed))
    return s


def run(s: SensorSuite, n: int, tr: TrueSignals | None = None, t0: float = 0.0) -> dict:
    """Measure n samples at t = t0 + k·dt with constant truth; stack per channel."""
    tr = truth() if tr is None else tr
    out = [s.measure(t0 + k * s.dt, tr) for k in range(n)]
    return {name: np.array([o[name] for o in out]) for name in CHANNEL_SIZES}


def check_std(samples: np.ndarray, expected: float) -> None:
    """Pooled sample std within N_SIGMA standard errors σ/√(2(N−1)) of ``expected``."""
    x = samples.ravel()
    se = expected / math.sqrt(2 * (x.size - 1))
    assert abs(x.std(ddof=1) - expected) < N_SIGMA * se
    assert abs(x.mean()) < N_SIGMA * expected / math.sqrt(x.size)


def test_default_encoder_step_is_two_pi_over_1024_counts():
    """Asserts that the default encoder resolution is 1024 counts per revolution."""
    assert SensorConfig().encoder_step_rad == pytest.approx(2 * math.pi / 1024, rel=1e-15)


def test_encoder_reading_is_floor_quantised_with_step_two_pi_over_counts():
    """Asserts that a slow angle ramp reads as a staircase of step 2π/counts at or below truth."""
    counts = 256
    step = 2 * math.pi / counts
    s = suite(SensorConfig.ideal(quantise_encoder=True, encoder_counts_per_rev=counts))
    angles = np.linspace(-1.0, 1.0, 4001)  # 1/8 of a count per sample
    reads = np.array([s.measure(0.0, truth(enc=(a, -a)))["encoder"] for a in angles])
    levels = np.unique(reads[:, 0])
    np.testing.assert_allclose(np.diff(levels), step, rtol=1e-9)
    assert levels.size == pytest.approx(2.0 / step, abs=1.5)
    # floor counter: reading <= truth < reading + step (1e-12 rad: float rounding of k·step)
    for col, sign in ((0, 1.0), (1, -1.0)):
        err = sign * angles - reads[:, col]
        assert err.min() > -1e-12
        assert err.max() < step + 1e-12


def test_default_encoder_finite_difference_speed_is_coarse_at_walking_speed():
    """Asserts the documented reason for 1024 counts: at 1 m/s (R = 0.3 m) and 1 kHz the finite
    difference speed takes only the values 0 and one count per ms."""
    s = suite(SensorConfig())
    omega = 1.0 / 0.3  # rad/s
    enc = np.array([s.measure(k * DT, truth(enc=(omega * k * DT,) * 2))["encoder"][0]
                    for k in range(500)])
    speeds = np.unique(np.round(np.diff(enc) / DT, 6))
    np.testing.assert_allclose(speeds, [0.0, 2 * math.pi / 1024 / DT], atol=1e-6)


def test_ideal_config_reads_truth_exactly():
    """Asserts that ideal sensors return the truth bit for bit (within the full scales)."""
    rng = np.random.default_rng(1)
    s = suite(SensorConfig.ideal())
    for k in range(50):
        tr = truth(enc=rng.uniform(-100, 100, 2), gyro=rng.uniform(-5, 5, 3),
                   acc=rng.uniform(-30, 30, 3), tq=rng.uniform(-50, 50, 2))
        out = s.measure(k * DT, tr)
        assert np.array_equal(out["encoder"], tr.encoder_rad)
        assert np.array_equal(out["gyro"], tr.gyro_rad_s)
        assert np.array_equal(out["accelerometer"], tr.accel_m_s2)
        assert np.array_equal(out["pushrim_torque"], tr.pushrim_torque_nm)


@pytest.mark.parametrize(
    ("field", "channel", "std"),
    [("gyro_noise_std_rad_s", "gyro", 0.01),
     ("accel_noise_std_m_s2", "accelerometer", 0.05),
     ("pushrim_noise_std_nm", "pushrim_torque", 0.2)],
)
def test_white_noise_has_the_configured_std_and_zero_mean(field, channel, std):
    """Asserts that each channel's noise std matches the config within 5 standard errors."""
    tr = truth(gyro=(0.1, -0.2, 0.3), acc=(1.0, 2.0, G), tq=(5.0, 6.0))
    s = suite(SensorConfig.ideal(**{field: std}))
    data = run(s, 20000, tr)
    exact = {"encoder": tr.encoder_rad, "gyro": tr.gyro_rad_s, "accelerometer": tr.accel_m_s2,
             "pushrim_torque": tr.pushrim_torque_nm}
    check_std(data[channel] - exact[channel], std)
    for other in CHANNEL_SIZES:  # the other channels stay exact
        if other != channel:
            assert np.array_equal(data[other], np.broadcast_to(exact[other], data[other].shape))


def test_gyro_bias_random_walk_variance_grows_linearly_with_time():
    """Asserts Var(b(t) − b(0)) = σ_w²·t at two times over 1000 independent generators × 3 axes
    (tolerance 5 standard errors of a variance estimate, σ²·√(2/(N−1))).

    The 1000 generators are the chairs of one SensorBatch (chair i draws from its own generator
    only, so each gives what a SensorSuite with that generator gives)."""
    sigma_w, dt, m = 0.02, 0.1, 1000
    cfg = SensorConfig.ideal(gyro_bias_walk_rad_s_sqrt_s=sigma_w)
    steps = (50, 100)
    sensors = SensorBatch([cfg] * m, dt)
    for seed in range(m):
        sensors.reset(seed, np.random.default_rng(seed))
    tr = truth()
    still = np.tile(np.concatenate((tr.encoder_rad, tr.gyro_rad_s, tr.accel_m_s2,
                                    tr.pushrim_torque_nm)), (m, 1))
    reads = {}
    for k in range(steps[-1] + 1):
        g = sensors.measure(np.full(m, k * dt), still)[:, CHANNEL_SLICES["gyro"]]
        if k in steps:
            reads[k] = g
    for k in steps:
        x = np.ravel(reads[k])
        expected = sigma_w**2 * k * dt
        se = expected * math.sqrt(2 / (x.size - 1))
        assert abs(np.mean(x**2) - expected) < N_SIGMA * se


def test_initial_gyro_bias_has_configured_std_and_is_constant_without_walk():
    """Asserts that reset draws a bias of the configured std that then stays fixed."""
    std = 0.005
    cfg = SensorConfig.ideal(gyro_initial_bias_std_rad_s=std)
    biases = []
    for seed in range(2000):
        s = suite(cfg, seed)
        first = s.measure(0.0, truth())["gyro"]
        later = s.measure(5.0, truth())["gyro"]
        assert np.array_equal(first, later)
        np.testing.assert_array_equal(first, s.gyro_bias_rad_s)
        biases.append(first)
    check_std(np.array(biases), std)


def test_readings_saturate_at_the_full_scales():
    """Asserts that out-of-range truth is clipped to ± full scale on every channel."""
    cfg = SensorConfig()
    s = suite(cfg)
    out = s.measure(0.0, truth(enc=(2e4, -2e4), gyro=(100.0, -100.0, 0.0),
                               acc=(1e3, -1e3, G), tq=(500.0, -500.0)))
    fs_g = math.radians(2000.0)
    fs_a = 16 * 9.80665
    np.testing.assert_array_equal(out["encoder"], [1e4, -1e4])
    np.testing.assert_array_equal(out["gyro"][:2], [fs_g, -fs_g])
    np.testing.assert_array_equal(out["accelerometer"][:2], [fs_a, -fs_a])
    np.testing.assert_array_equal(out["pushrim_torque"], [200.0, -200.0])


def test_default_readings_lie_inside_the_observation_bounds():
    """Asserts that bounds are finite, shaped per channel and contain noisy default readings."""
    s = suite(SensorConfig())
    bounds = s.bounds()
    assert bounds.keys() == observation_bounds(SensorConfig()).keys() == CHANNEL_SIZES.keys()
    for k in range(200):
        out = s.measure(k * DT, truth(enc=(9999.999, -9999.999), gyro=(34.9, 0.0, -34.9),
                                      tq=(199.9, -199.9)))
        for name, (low, high) in bounds.items():
            assert low.shape == high.shape == out[name].shape == (CHANNEL_SIZES[name],)
            assert np.all(np.isfinite(low)) and np.all(np.isfinite(high))
            assert np.all(low <= out[name]) and np.all(out[name] <= high)
            assert out[name].dtype == np.float64


def test_same_seed_gives_identical_readings_and_other_seeds_differ():
    """Asserts bit-identical readings for equal seeds (faults included) and different ones else."""
    cfg = SensorConfig(faults=(gyro_noise_burst(start_s=0.05), Stuck("accelerometer", 0.08)))

    def seq(seed):
        data = run(suite(cfg, seed), 100, truth(enc=(0.3, 0.4), tq=(5.0, 5.0)))
        return np.concatenate([data[c].ravel() for c in CHANNEL_SIZES])

    assert np.array_equal(seq(7), seq(7))
    assert not np.array_equal(seq(7), seq(8))


def test_reset_restarts_the_random_sequence():
    """Asserts that resetting with an equally seeded generator reproduces the readings."""
    s = suite(SensorConfig(), 3)
    a = run(s, 20)["gyro"]
    s.reset(np.random.default_rng(3))
    assert np.array_equal(a, run(s, 20)["gyro"])


def test_returned_arrays_are_new_on_every_call():
    """Asserts that mutating a returned reading does not change later readings."""
    s = suite(SensorConfig.ideal())
    first = s.measure(0.0, truth(tq=(1.0, 2.0)))
    first["pushrim_torque"][:] = 99.0
    assert np.array_equal(s.measure(DT, truth(tq=(1.0, 2.0)))["pushrim_torque"], [1.0, 2.0])


def test_gyro_noise_burst_raises_the_std_only_after_its_start():
    """Asserts that the burst leaves readings exact before start_s and adds its std after."""
    start, std = 2.0, 0.05
    s = suite(SensorConfig.ideal(faults=(gyro_noise_burst(start_s=start, std_rad_s=std),)))
    before = run(s, int(start / DT), truth())
    assert np.all(before["gyro"] == 0.0)
    after = run(s, 10000, truth(), t0=start)
    check_std(after["gyro"], std)
    assert np.all(after["accelerometer"] == [0.0, 0.0, G])


def test_noise_burst_on_one_axis_leaves_the_others_exact():
    """Asserts that a burst with index=1 only disturbs that axis."""
    s = suite(SensorConfig.ideal(faults=(NoiseBurst("accelerometer", 0.0, 0.1, index=1),)))
    data = run(s, 5000)["accelerometer"]
    assert np.all(data[:, 0] == 0.0) and np.all(data[:, 2] == G)
    check_std(data[:, 1], 0.1)


def test_bias_step_adds_its_offset_inside_its_window_only():
    """Asserts that a BiasStep offsets the chosen axis for start_s <= t < end_s."""
    f = BiasStep("accelerometer", 0.5, 0.3, end_s=0.8, index=2)
    s = suite(SensorConfig.ideal(faults=(f,)))
    for t, expected in ((0.499, G), (0.5, G + 0.3), (0.799, G + 0.3), (0.8, G)):
        out = s.measure(t, truth())["accelerometer"]
        assert out[2] == expected
        assert out[0] == out[1] == 0.0


def test_stuck_sensor_holds_the_last_good_value_until_it_recovers():
    """Asserts that Stuck repeats the last reading before start_s on its axis, then recovers."""
    s = suite(SensorConfig.ideal(faults=(Stuck("encoder", 0.5, end_s=1.0, index=0),)))
    for k in range(1500):
        t = k * DT
        out = s.measure(t, truth(enc=(t, 2 * t)))["encoder"]
        assert out[1] == 2 * t
        if t < 0.5 - DT / 2 or t >= 1.0:
            assert out[0] == t
        else:
            assert out[0] == pytest.approx(0.5 - DT, abs=1e-15)


def test_dropout_gives_nan_only_on_the_chosen_axis_and_window():
    """Asserts that Dropout makes the chosen axis NaN inside its window and nothing else."""
    s = suite(SensorConfig.ideal(faults=(Dropout("pushrim_torque", 0.2, end_s=0.3, index=1),)))
    for k in range(400):
        t = k * DT
        out = s.measure(t, truth(tq=(4.0, 5.0)))
        inside = 0.2 <= t < 0.3
        assert out["pushrim_torque"][0] == 4.0
        assert np.isnan(out["pushrim_torque"][1]) == inside
        assert not np.isnan(out["gyro"]).any()


def test_dropout_takes_precedence_over_stuck():
    """Asserts the documented order: Stuck is applied before Dropout, so NaN wins."""
    faults = (Dropout("gyro", 0.0), Stuck("gyro", 0.0))
    out = suite(SensorConfig.ideal(faults=faults)).measure(0.0, truth())
    assert np.isnan(out["gyro"]).all()


def test_make_sensor_config_dispatches_presets_and_rejects_unknown_names():
    """Asserts the preset names, pass-through, and a ConfigError listing the allowed names."""
    assert make_sensor_config(None) == make_sensor_config("default") == SensorConfig()
    assert make_sensor_config("ideal") == SensorConfig.ideal()
    cfg = SensorConfig(gyro_noise_std_rad_s=0.1)
    assert make_sensor_config(cfg) is cfg
    with pytest.raises(ConfigError, match="'ideal'"):
        make_sensor_config("perfect")


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [({"encoder_counts_per_rev": 0}, "encoder_counts_per_rev"),
     ({"encoder_counts_per_rev": 10.5}, "encoder_counts_per_rev"),
     ({"encoder_counts_per_rev": True}, "encoder_counts_per_rev"),
     ({"quantise_encoder": 1}, "quantise_encoder"),
     ({"gyro_noise_std_rad_s": -0.1}, "gyro_noise_std_rad_s"),
     ({"gyro_bias_walk_rad_s_sqrt_s": math.nan}, "gyro_bias_walk_rad_s_sqrt_s"),
     ({"gyro_initial_bias_std_rad_s": math.inf}, "gyro_initial_bias_std_rad_s"),
     ({"accel_noise_std_m_s2": -1.0}, "accel_noise_std_m_s2"),
     ({"pushrim_noise_std_nm": "x"}, "pushrim_noise_std_nm"),
     ({"encoder_range_rad": 0.0}, "encoder_range_rad"),
     ({"gyro_full_scale_rad_s": -1.0}, "gyro_full_scale_rad_s"),
     ({"accel_full_scale_m_s2": math.inf}, "accel_full_scale_m_s2"),
     ({"pushrim_full_scale_nm": 0.0}, "pushrim_full_scale_nm"),
     ({"faults": ("burst",)}, "faults")],
)
def test_bad_sensor_config_raises_config_error_naming_the_field(kwargs, field):
    """Asserts that each invalid field raises a ConfigError whose message names it."""
    with pytest.raises(ConfigError, match=field):
        SensorConfig(**kwargs)


@pytest.mark.parametrize(
    ("make", "field"),
    [(lambda: NoiseBurst(channel="lidar"), "channel"),
     (lambda: NoiseBurst(std=-1.0), "std"),
     (lambda: BiasStep("gyro", 1.0, math.nan), "bias"),
     (lambda: Stuck("gyro", 1.0, index=3), "index"),
     (lambda: Stuck("encoder", 1.0, index=2), "index"),
     (lambda: Dropout("gyro", 2.0, end_s=1.0), "end_s"),
     (lambda: Dropout("gyro", -1.0), "start_s")],
)
def test_bad_fault_raises_config_error_naming_the_field(make, field):
    """Asserts that each invalid fault field raises a ConfigError whose message names it."""
    with pytest.raises(ConfigError, match=field):
        make()


def test_suite_rejects_bad_dt_and_measuring_before_reset():
    """Asserts ConfigError for dt <= 0 and RuntimeError when measure precedes reset."""
    with pytest.raises(ConfigError, match="dt"):
        SensorSuite(SensorConfig(), 0.0)
    with pytest.raises(RuntimeError, match="reset"):
        SensorSuite(SensorConfig(), DT).measure(0.0, truth())


def test_wrongly_shaped_truth_raises_value_error():
    """Asserts that truth arrays with the wrong number of values are refused."""
    bad = TrueSignals(np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(2))
    with pytest.raises(ValueError, match="shapes"):
        suite(SensorConfig()).measure(0.0, bad)


def _reference_suite(config: SensorConfig, seed: int) -> SensorSuite:
    """The same config with a fault that never fires: the one-sample-at-a-time path."""
    never = Stuck("encoder", start_s=1e9)
    return suite(dataclasses.replace(config, faults=(never,)), seed)


@pytest.mark.parametrize("config", [SensorConfig(), SensorConfig(gyro_bias_walk_rad_s_sqrt_s=0.0),
                                    SensorConfig.ideal()])
def test_block_drawn_noise_equals_one_sample_at_a_time_across_block_boundaries(config):
    """Asserts that the fault-free path (noise drawn NOISE_BLOCK samples at once) gives the
    readings and gyro bias of the per-sample path bit for bit over 2.5 blocks."""
    fast, ref = suite(config, 11), _reference_suite(config, 11)
    rng = np.random.default_rng(0)
    for k in range(int(2.5 * NOISE_BLOCK)):
        tr = truth(enc=rng.normal(0, 3, 2), gyro=rng.normal(0, 1, 3), acc=rng.normal(0, 9, 3),
                   tq=rng.normal(0, 20, 2))
        a, b = fast.measure(k * DT, tr), ref.measure(k * DT, tr)
        for name in CHANNEL_SIZES:
            assert np.array_equal(a[name], b[name]), (k, name)
        assert np.array_equal(fast.gyro_bias_rad_s, ref.gyro_bias_rad_s), k


def test_pickled_suite_continues_mid_block_and_reset_discards_the_block():
    """Asserts that a suite pickled in the middle of a noise block continues identically, and
    that reset with an equally seeded generator restarts the readings from the first sample."""
    s = suite(SensorConfig(), 9)
    first = run(s, 10)["gyro"]
    run(s, NOISE_BLOCK // 2)
    clone = pickle.loads(pickle.dumps(s))
    assert np.array_equal(run(s, NOISE_BLOCK)["gyro"], run(clone, NOISE_BLOCK)["gyro"])
    s.reset(np.random.default_rng(9))
    assert np.array_equal(run(s, 10)["gyro"], first)


def test_each_chair_of_a_batch_reads_as_its_own_suite_whatever_its_neighbours():
    """Asserts that in a SensorBatch of chairs with different configs (noise, faults, encoder
    resolution) each chair's readings equal a one-chair suite's with the same generator, bit
    for bit, when all chairs are measured and when only some are."""
    configs = (SensorConfig(), SensorConfig.ideal(faults=(Dropout("gyro", 0.002),)),
               SensorConfig(encoder_counts_per_rev=64,
                            faults=(gyro_noise_burst(start_s=0.001), Stuck("encoder", 0.003))))
    batch = SensorBatch(configs, DT)
    singles = [suite(c, 10 + i) for i, c in enumerate(configs)]
    for i in range(3):
        batch.reset(i, np.random.default_rng(10 + i))
    rng = np.random.default_rng(0)
    for k in range(2 * NOISE_BLOCK + 3):
        tr = rng.normal(0.0, 3.0, (3, 10))
        chairs = None if k % 3 else np.array([0, 2])
        idx = [0, 1, 2] if chairs is None else [0, 2]
        out = batch.measure(np.full(len(idx), k * DT), tr[idx], chairs)
        for j, i in enumerate(idx):
            ref = singles[i].measure(k * DT, truth(tr[i, 0:2], tr[i, 2:5], tr[i, 5:8],
                                                   tr[i, 8:10]))
            np.testing.assert_array_equal(out[j], np.concatenate(list(ref.values())))
