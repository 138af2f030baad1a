"""Sensor realism: encoder quantisation, MEMS gyro/accelerometer noise and bias, push-rim torque
noise, saturation and injected faults (pure numpy, no MuJoCo import).

The env computes the ground truth from MuJoCo every control step as a :class:`TrueSignals` and
calls :meth:`SensorSuite.measure`; the returned dict is the observation. MuJoCo's XML ``noise``
attribute does nothing, so all realism lives here, seeded from the env's ``np_random``.

Per-sample pipeline of :meth:`SensorSuite.measure` (the order is part of the contract):

1. truth;
2. gyro bias: initial bias drawn at :meth:`SensorSuite.reset` plus a random walk
   ``b[k+1] = b[k] + σ_w √dt · N(0, 1)`` (the sample at ``t = k·dt`` carries ``b[k]``, so
   ``Var(b[k] − b[0]) = σ_w² · k·dt``);
3. white Gaussian noise on gyro, accelerometer and push-rim torque (none on the encoder);
4. additive faults (:class:`~wheelchair_env.faults.BiasStep`,
   :class:`~wheelchair_env.faults.NoiseBurst`) in the order listed in ``SensorConfig.faults``;
5. encoder quantisation ``count = floor(angle / step)``, ``reading = count · step``;
6. saturation: every reading is clipped to its full scale (:func:`observation_bounds`);
7. :class:`~wheelchair_env.faults.Stuck`, then :class:`~wheelchair_env.faults.Dropout` (NaN).

All random numbers of one sample come from a single ``rng.standard_normal(n)`` call, so the same
seed gives bit-identical readings. Without faults the draws of ``NOISE_BLOCK`` samples are made
at once, ``rng.standard_normal((NOISE_BLOCK, n))``: the generator yields the same numbers in the
same order as ``NOISE_BLOCK`` single calls, the white noise is scaled and the bias walk summed
(``cumsum``, carried from block to block) with the same floating-point operations in the same
order, so sample ``k`` carries the same noise bit for bit wherever the block boundaries fall.
The block is drawn when its first sample is measured and discarded by :meth:`SensorSuite.reset`.
The generator is thus up to ``NOISE_BLOCK`` samples ahead: anything else drawing from it during
an episode (e.g. a push function handed the generator at reset) gets later numbers than with
per-sample draws; runs stay deterministic per seed. With faults, each sample draws its own
numbers (bursts add draws). Measured cost per sample (callgrind, CPython 3.11, numpy 2.4,
default config): :meth:`SensorSuite.sample_values` (the env's hot path: Python floats in and
out, the env packs them with its own values into one buffer) ≈ 11k instructions, the block
draw spread over its samples included; :meth:`SensorSuite.measure_values` adds ≈ 10k for the
array, its four views and the dict; the faulty path takes about a dozen numpy calls on 2- to
10-element arrays, each ≈ 0.5-1 µs.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from wheelchair_env.errors import ConfigError, check_range
from wheelchair_env.faults import (
    CHANNEL_SIZES,
    CHANNELS,
    BiasStep,
    Dropout,
    Fault,
    NoiseBurst,
    Stuck,
)

#: Samples whose noise is drawn in one call when there are no faults (≈ 90 kB of floats per
#: suite; the draw costs ≈ 1 ms and is spread over 1 s of 1 kHz samples).
NOISE_BLOCK = 1024

#: Standard gravity, m/s² (ISO 80000-3), used only to express the accelerometer full scale in g.
STANDARD_GRAVITY_M_S2 = 9.80665

# Layout of the internal 10-vector: encoder 0:2, gyro 2:5, accelerometer 5:8, push-rim 8:10.
_OFFSET: dict[str, int] = {}
_n = 0
for _name in CHANNELS:
    _OFFSET[_name] = _n
    _n += CHANNEL_SIZES[_name]
_N_SLOTS = _n
del _n, _name
_ENC = slice(_OFFSET["encoder"], _OFFSET["encoder"] + 2)
_GYRO = slice(_OFFSET["gyro"], _OFFSET["gyro"] + 3)
_ACC = slice(_OFFSET["accelerometer"], _OFFSET["accelerometer"] + 3)
_PUSH = slice(_OFFSET["pushrim_torque"], _OFFSET["pushrim_torque"] + 2)
_floor = math.floor
_array = np.array


@dataclass(frozen=True, slots=True)
class TrueSignals:
    """Ground truth of one control step, computed by the env from MuJoCo.

    Not validated (it is built every 1 ms step); arrays must be finite float arrays of the
    shapes below.

    Attributes:
        encoder_rad: (2,) left, right wheel angle relative to the frame (what a hub encoder
            sees), continuous (not wrapped), rad, + rolling forward.
        gyro_rad_s: (3,) frame angular velocity in frame axes (x forward, y left, z up), rad/s.
        accel_m_s2: (3,) specific force in frame axes, gravity included (reads +g on z at rest
            on level ground), m/s².
        pushrim_torque_nm: (2,) left, right hand-rim torque the rider actually applies, N·m,
            + forward.
    """

    encoder_rad: np.ndarray
    gyro_rad_s: np.ndarray
    accel_m_s2: np.ndarray
    pushrim_torque_nm: np.ndarray


def _check_nonneg(field: str, value: float, unit: str) -> None:
    check_range(field, value, 0.0, math.inf, unit, high_inclusive=False)


def _check_pos(field: str, value: float, unit: str) -> None:
    check_range(field, value, 0.0, math.inf, unit, low_inclusive=False, high_inclusive=False)


@dataclass(frozen=True)
class SensorConfig:
    """Noise, resolution, full scales and faults of the sensor suite.

    Defaults describe a low-cost power-assist wheelchair: a low-resolution hub encoder (the
    paper's point is that finite differences of such an encoder are poor at low speed) and a
    consumer MEMS IMU sampled at the 1 kHz control rate.

    Attributes:
        encoder_counts_per_rev: encoder counts per wheel revolution, integer ≥ 1; step
            2π/counts. Default 1024 (step 6.1 mrad): at 1 m/s a 0.3 m wheel turns 3.3 rad/s,
            i.e. 3.3 mrad per 1 ms sample, less than one count, so the 1 kHz finite-difference
            speed jumps between 0 and 6.1 rad/s: the low-speed problem of SPEC §3 / Fig. 4.
            Like a real counter the reading is floored, so it lags the angle by step/2 on
            average (an observer may add step/2; the env does not).
        quantise_encoder: quantise the encoder (default ``True``); ``False`` gives the
            continuous angle (used by :meth:`ideal`).
        gyro_noise_std_rad_s: white noise per sample, rad/s. Default 0.005: a consumer MEMS
            noise density of 0.01 °/s/√Hz (MPU-6000 0.005, BMI088 0.014 °/s/√Hz) over the
            500 Hz Nyquist band of 1 kHz sampling gives 0.01·√500 = 0.22 °/s = 0.0039 rad/s,
            rounded up for mounting vibration.
        gyro_bias_walk_rad_s_sqrt_s: bias random-walk intensity σ_w, rad/s/√s; increments are
            N(0, σ_w²·dt). Default 1e-4: an Allan rate random walk of ~1e-5 rad/s/√s for
            consumer MEMS, raised ×10 to lump thermal drift, so that bias drift is measurable
            within a 20 s run (σ_w·√20 s = 4.5e-4 rad/s).
        gyro_initial_bias_std_rad_s: std of the bias drawn at reset, rad/s. Default 0.005
            (0.29 °/s): the residual after a start-up zero-rate calibration of a gyro whose
            raw offset is ±1 °/s (BMI088 datasheet); integrating it drifts ~0.1 rad in 20 s.
        accel_noise_std_m_s2: white noise per sample, m/s². Default 0.05: 200 µg/√Hz (BMI088
            175, MPU-6000 400 µg/√Hz) over 500 Hz = 4.5 mg = 0.044 m/s², rounded up.
        pushrim_noise_std_nm: white noise per sample, N·m. Default 0.2: 0.1 % of the push-rim
            full scale, typical of a strain-gauge bridge amplifier.
        encoder_range_rad: encoder reading is clipped to ±this, rad. Default 1e4 rad: 3 km of
            travel with a 0.3 m wheel, far beyond any 10-20 s episode (~40 m, 130 rad); it only
            exists so that the observation Box is finite.
        gyro_full_scale_rad_s: gyro saturation, rad/s. Default 2000 °/s = 34.9 rad/s, the
            largest range of common MEMS gyros (BMI088, MPU-6000).
        accel_full_scale_m_s2: accelerometer saturation, m/s². Default 16 g = 156.9 m/s²,
            the largest common MEMS range (MPU-6000; BMI088 goes to 24 g).
        pushrim_full_scale_nm: push-rim torque sensor saturation, N·m. Default 200: well above
            peak human push-rim torques (10-25 N·m level, 40+ N·m on ramps and starts).
        faults: injected faults (:mod:`wheelchair_env.faults`); a list is stored as a tuple.
    """

    encoder_counts_per_rev: int = 1024
    quantise_encoder: bool = True
    gyro_noise_std_rad_s: float = 0.005
    gyro_bias_walk_rad_s_sqrt_s: float = 1e-4
    gyro_initial_bias_std_rad_s: float = 0.005
    accel_noise_std_m_s2: float = 0.05
    pushrim_noise_std_nm: float = 0.2
    encoder_range_rad: float = 1e4
    gyro_full_scale_rad_s: float = math.radians(2000.0)
    accel_full_scale_m_s2: float = 16.0 * STANDARD_GRAVITY_M_S2
    pushrim_full_scale_nm: float = 200.0
    faults: tuple[Fault, ...] = ()

    def __post_init__(self) -> None:
        c = self.encoder_counts_per_rev
        if isinstance(c, bool) or not isinstance(c, int | np.integer) or c < 1:
            raise ConfigError("encoder_counts_per_rev", c, "integer ≥ 1")
        if not isinstance(self.quantise_encoder, bool | np.bool_):
            raise ConfigError("quantise_encoder", self.quantise_encoder, "True or False")
        _check_nonneg("gyro_noise_std_rad_s", self.gyro_noise_std_rad_s, "rad/s")
        _check_nonneg("gyro_bias_walk_rad_s_sqrt_s", self.gyro_bias_walk_rad_s_sqrt_s, "rad/s/√s")
        _check_nonneg("gyro_initial_bias_std_rad_s", self.gyro_initial_bias_std_rad_s, "rad/s")
        _check_nonneg("accel_noise_std_m_s2", self.accel_noise_std_m_s2, "m/s²")
        _check_nonneg("pushrim_noise_std_nm", self.pushrim_noise_std_nm, "N·m")
        _check_pos("encoder_range_rad", self.encoder_range_rad, "rad")
        _check_pos("gyro_full_scale_rad_s", self.gyro_full_scale_rad_s, "rad/s")
        _check_pos("accel_full_scale_m_s2", self.accel_full_scale_m_s2, "m/s²")
        _check_pos("pushrim_full_scale_nm", self.pushrim_full_scale_nm, "N·m")
        faults = self.faults
        if isinstance(faults, list):
            faults = tuple(faults)
            object.__setattr__(self, "faults", faults)
        if not isinstance(faults, tuple) or not all(isinstance(f, Fault) for f in faults):
            raise ConfigError("faults", self.faults, "a tuple of wheelchair_env.faults.Fault")

    @classmethod
    def ideal(cls, **overrides: object) -> SensorConfig:
        """Perfect sensors: no noise, no bias, no quantisation, no faults.

        Readings equal the truth exactly as long as it stays within the full scales (those
        still apply, so that readings stay inside the observation Box).

        Args:
            **overrides: fields to change on top of the ideal config, e.g. ``faults=(...)``.
        """
        base = cls(
            quantise_encoder=False,
            gyro_noise_std_rad_s=0.0,
            gyro_bias_walk_rad_s_sqrt_s=0.0,
            gyro_initial_bias_std_rad_s=0.0,
            accel_noise_std_m_s2=0.0,
            pushrim_noise_std_nm=0.0,
        )
        return dataclasses.replace(base, **overrides) if overrides else base

    @property
    def encoder_step_rad(self) -> float:
        """Encoder quantisation step 2π/counts, rad (0 when ``quantise_encoder`` is False)."""
        return 2.0 * math.pi / self.encoder_counts_per_rev if self.quantise_encoder else 0.0


SENSOR_PRESETS: tuple[str, ...] = ("default", "ideal")


def make_sensor_config(spec: str | SensorConfig | None) -> SensorConfig:
    """Build a :class:`SensorConfig` from a preset name or pass one through.

    Args:
        spec: ``None`` or ``"default"`` → ``SensorConfig()``; ``"ideal"`` →
            ``SensorConfig.ideal()``; a ``SensorConfig`` is returned unchanged.

    Raises:
        ConfigError: unknown name or type; the message lists the allowed values.
    """
    if isinstance(spec, SensorConfig):
        return spec
    if spec is None or (isinstance(spec, str) and spec == "default"):
        return SensorConfig()
    if isinstance(spec, str) and spec == "ideal":
        return SensorConfig.ideal()
    raise ConfigError("sensors", spec, "one of 'default', 'ideal', None or a SensorConfig")


def observation_bounds(config: SensorConfig) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Finite ``(low, high)`` float64 arrays per channel for the Gymnasium ``Box`` spaces.

    Readings are clipped to these bounds (saturation), except :class:`Dropout` NaNs.
    """
    full = {
        "encoder": config.encoder_range_rad,
        "gyro": config.gyro_full_scale_rad_s,
        "accelerometer": config.accel_full_scale_m_s2,
        "pushrim_torque": config.pushrim_full_scale_nm,
    }
    out = {}
    for name in CHANNELS:
        high = np.full(CHANNEL_SIZES[name], float(full[name]))
        out[name] = (-high, high)
    return out


def _slot(fault: Fault) -> slice:
    first, stop = fault.axes()
    off = _OFFSET[fault.channel]
    return slice(off + first, off + stop)


class SensorSuite:
    """Turns :class:`TrueSignals` into noisy, quantised, saturated, possibly faulty readings.

    Call :meth:`reset` with the env's generator at every episode start, then :meth:`measure`
    once per control period ``dt`` (the bias random walk advances one ``dt`` per call).

    Args:
        config: the sensor configuration.
        dt: control period, s (> 0).
    """

    def __init__(self, config: SensorConfig, dt: float) -> None:
        if not isinstance(config, SensorConfig):
            raise ConfigError("config", config, "a SensorConfig")
        _check_pos("dt", dt, "s")
        self._config = config
        self._dt = float(dt)
        lo, hi = [], []
        for low, high in observation_bounds(config).values():
            lo.append(low)
            hi.append(high)
        self._lo = np.concatenate(lo)
        self._hi = np.concatenate(hi)
        self._step = config.encoder_step_rad
        # Base draws of one sample, fixed layout: [white noise of slots 2:10 (gyro x3,
        # accelerometer x3, push-rim x2) | bias-walk increments (x3, only if σ_w > 0)].
        # Nothing is drawn when every std is zero (ideal sensors). Zero-std slots of a partly
        # noisy config still draw and add exactly 0.0: one vector op is cheaper than indexing.
        walk = float(config.gyro_bias_walk_rad_s_sqrt_s) * math.sqrt(self._dt)
        scale = [float(config.gyro_noise_std_rad_s)] * 3 + [
            float(config.accel_noise_std_m_s2)] * 3 + [float(config.pushrim_noise_std_nm)] * 2
        self._init_bias_std = float(config.gyro_initial_bias_std_rad_s)
        self._has_walk = walk > 0.0
        if self._has_walk:
            scale += [walk] * 3
        if not any(scale) and self._init_bias_std == 0.0:
            scale = []
        self._scale = np.array(scale)
        self._n_base = len(scale)
        # Added to the scaled draws; its first three entries are the current gyro bias.
        self._offset = np.zeros(self._n_base)
        # Faults, compiled to slices of the 10-vector.
        self._additive: list[tuple[Fault, slice, float]] = []
        self._stuck: list[tuple[Fault, slice]] = []
        self._dropout: list[tuple[Fault, slice]] = []
        for f in config.faults:
            if isinstance(f, BiasStep):
                self._additive.append((f, _slot(f), float(f.bias)))
            elif isinstance(f, NoiseBurst):
                self._additive.append((f, _slot(f), float(f.std)))
            elif isinstance(f, Stuck):
                self._stuck.append((f, _slot(f)))
            elif isinstance(f, Dropout):
                self._dropout.append((f, _slot(f)))
            else:
                raise ConfigError("faults", f, "BiasStep, NoiseBurst, Stuck or Dropout")
        # Without faults, one sample is computed on Python floats (`sample_values`): a dozen
        # numpy calls on 10-element arrays cost more than the physics step they follow. The
        # arithmetic is the same, in the same order, so the two paths agree bit for bit.
        self._plain = not (self._additive or self._stuck or self._dropout)
        self._lo_list = self._lo.tolist()
        self._hi_list = self._hi.tolist()
        self._bias = [0.0, 0.0, 0.0]  # gyro bias of the plain path, rad/s (next block's b[0])
        # Noise block of the plain path: rows of the 8 additive noises of slots 2:10 (gyro
        # white noise + bias b[k], accelerometer, push rim), the bias of each row (+ one after),
        # and the next row to use (NOISE_BLOCK: draw a new block).
        self._rows: list[tuple[float, ...]] | None = None  # the block as tuples, when asked for
        self._block: np.ndarray | None = None  # the block, (NOISE_BLOCK, 8)
        self._bias_rows: np.ndarray | None = None
        self._k = NOISE_BLOCK
        # Saturation test of the plain path: squared full scales per channel (the bounds are
        # symmetric); a channel whose sum of squares is below it cannot saturate.
        h = self._hi_list
        self._sq = (h[0] * h[0], h[2] * h[2], h[5] * h[5], h[8] * h[8])
        if not all(h[i] == -self._lo_list[i] and h[i] == h[j] for i, j in
                   ((0, 1), (2, 3), (3, 4), (5, 6), (6, 7), (8, 9), (1, 1), (4, 4), (7, 7),
                    (9, 9))):
            raise RuntimeError("observation bounds must be symmetric and equal per channel")
        self._rng: np.random.Generator | None = None
        self._held: list[np.ndarray | None] = [None] * len(self._stuck)
        self._prev: np.ndarray | None = None

    @property
    def config(self) -> SensorConfig:
        """The configuration (read-only)."""
        return self._config

    @property
    def dt(self) -> float:
        """Control period, s."""
        return self._dt

    @property
    def gyro_bias_rad_s(self) -> np.ndarray:
        """Copy of the current intrinsic gyro bias (frame axes), rad/s; ground truth for tests
        and ``info``, never part of the observation."""
        if self._plain:
            if self._bias_rows is None:
                return np.array(self._bias)
            return self._bias_rows[self._k].copy()
        return self._offset[:3].copy() if self._n_base else np.zeros(3)

    def bounds(self) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """Observation bounds per channel; see :func:`observation_bounds`."""
        return observation_bounds(self._config)

    def reset(self, rng: np.random.Generator) -> None:
        """Start an episode: draw the initial gyro bias and clear fault state.

        Args:
            rng: the only source of randomness from now on (pass the env's ``np_random``).
        """
        if not isinstance(rng, np.random.Generator):
            raise TypeError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
        self._rng = rng
        self._offset[:] = 0.0
        if self._init_bias_std > 0.0:
            self._offset[:3] = self._init_bias_std * rng.standard_normal(3)
        self._bias = self._offset[:3].tolist() if self._n_base else [0.0, 0.0, 0.0]
        self._rows = None
        self._block = None
        self._bias_rows = None
        self._k = NOISE_BLOCK
        self._held = [None] * len(self._stuck)
        self._prev = None

    def measure(self, t: float, truth: TrueSignals) -> dict[str, np.ndarray]:
        """Readings of one sample at time ``t``.

        Args:
            t: simulation time, s (used for the fault windows only).
            truth: the ground truth of this step.

        Returns:
            ``{"encoder": (2,) rad, "gyro": (3,) rad/s, "accelerometer": (3,) m/s²,
            "pushrim_torque": (2,) N·m}``, float64 arrays that are views of one buffer
            allocated anew on each call (never reused). NaN marks a dropped-out axis.
        """
        y = np.concatenate(
            (truth.encoder_rad, truth.gyro_rad_s, truth.accel_m_s2, truth.pushrim_torque_nm)
        )
        if y.shape != (_N_SLOTS,):
            raise ValueError(f"TrueSignals arrays must have shapes (2,), (3,), (3,), (2,); "
                             f"got {y.shape[0]} values in total")
        if y.dtype != np.float64:
            y = y.astype(np.float64)
        return self.measure_vector(t, y)

    def measure_vector(self, t: float, y: np.ndarray) -> dict[str, np.ndarray]:
        """Like :meth:`measure`, from the truth packed in one new float64 array (10,).

        The layout is encoder (2), gyro (3), accelerometer (3), push-rim torque (2). ``y`` is
        modified in place and becomes the buffer of the returned readings: pass a fresh array.
        No dataclass, no concatenation (the env itself uses :meth:`sample_values`).
        """
        rng = self._rng
        if rng is None:
            raise RuntimeError("SensorSuite.measure called before reset(rng)")
        if self._plain:
            return self._measure_plain(t, y)
        nb = self._n_base
        n = nb
        bursts = None
        if self._additive:
            bursts = [(f, s, v) for f, s, v in self._additive if f.start_s <= t < f.end_s]
            n += sum(s.stop - s.start for f, s, _ in bursts if isinstance(f, NoiseBurst))
        if n:
            # One draw for the whole sample: [base draws | burst draws].
            z = rng.standard_normal(n)
        if nb:
            zb = z if n == nb else z[:nb]
            zb *= self._scale
            zb += self._offset  # gyro bias b[k] onto the gyro noise
            y[2:10] += zb[:8]
            if self._has_walk:
                self._offset[:3] += zb[8:11]  # b[k+1] = b[k] + σ_w √dt N(0, 1)
        if bursts:
            k = nb
            for f, s, v in bursts:
                if isinstance(f, NoiseBurst):
                    m = s.stop - s.start
                    y[s] += v * z[k:k + m]
                    k += m
                else:
                    y[s] += v
        if self._step:
            # Python floats: cheaper than three ufunc calls on a 2-element view.
            st = self._step
            a, b = y[_ENC].tolist()
            y[0] = math.floor(a / st) * st
            y[1] = math.floor(b / st) * st
        y.clip(self._lo, self._hi, out=y)
        if self._stuck:
            self._apply_stuck(t, y)
        for f, s in self._dropout:
            if f.start_s <= t < f.end_s:
                y[s] = np.nan
        return {"encoder": y[0:2], "gyro": y[2:5], "accelerometer": y[5:8],
                "pushrim_torque": y[8:10]}

    def measure_values(self, t: float, v: Sequence[float]) -> dict[str, np.ndarray]:
        """Like :meth:`measure_vector`, from the truth as 10 Python floats (same layout).

        ``v`` is not modified. The readings are views of one new array; see
        :meth:`sample_values` for the floats themselves.
        """
        y = _array(self.sample_values(t, v))
        return {"encoder": y[_ENC], "gyro": y[_GYRO], "accelerometer": y[_ACC],
                "pushrim_torque": y[_PUSH]}

    @property
    def plain_sampling(self) -> bool:
        """True when samples come from the fault-free float path (:meth:`noise_row` and
        :meth:`sample_with`): no faults configured, and reset with a generator."""
        return self._plain and self._rng is not None

    def sample_values(self, t: float, v: Sequence[float]) -> tuple[float, ...]:
        """One sample as 10 Python floats, from the truth as 10 Python floats (same layout).

        The env's hot path: it packs these floats with its own into one buffer per step.
        Without faults the sample is computed on floats with the noise of a pre-drawn block
        (no numpy call); with faults it goes through :meth:`measure_vector`. ``v`` is not
        modified; the two paths give the same numbers bit for bit.
        """
        if not self._plain or self._rng is None:
            return tuple(self.measure_vector(t, np.array(v, dtype=np.float64))
                         ["encoder"].base.tolist())
        return self.sample_with(self.noise_row(), v)

    def plain_constants(self) -> tuple[float, tuple[float, ...], list[float], list[float]]:
        """What :meth:`sample_with` uses besides its arguments: the encoder step (rad, 0 for
        none), the squared full scales of encoder, gyro, accelerometer and push rim, and the
        10 readings' lower and upper bounds (the env's compiled step kernel copies them)."""
        return float(self._step or 0.0), self._sq, list(self._lo_list), list(self._hi_list)

    def noise_row(self) -> tuple[float, ...] | None:
        """The 8 additive noises of the next fault-free sample (gyro white noise + bias b[k]
        x3, accelerometer x3, push rim x2), consumed; None when nothing is drawn (ideal).
        For :attr:`plain_sampling` only."""
        block, k = self.noise_slot()
        if block is None:
            return None
        rows = self._rows
        if rows is None:  # tuples of floats: left alone by the gc
            rows = self._rows = list(map(tuple, block.tolist()))
        return rows[k]

    def noise_slot(self) -> tuple[np.ndarray | None, int]:
        """Like :meth:`noise_row`, as (the block, a C-contiguous (NOISE_BLOCK, 8) float64
        array, and the row to use), consumed; (None, 0) when nothing is drawn. The env's
        compiled step kernel reads the row in place: no Python floats are made for it."""
        if not self._n_base:
            return None, 0
        k = self._k
        if k == NOISE_BLOCK:
            self._draw_block()
            k = 0
        self._k = k + 1
        return self._block, k

    def sample_with(self, noise: tuple[float, ...] | None,
                    v: Sequence[float]) -> tuple[float, ...]:
        """The fault-free sample from the truth ``v`` (10 floats) and a :meth:`noise_row`:
        noise added, encoders quantised, readings past full scale clipped."""
        e0, e1, g0, g1, g2, c0, c1, c2, p0, p1 = v
        if noise is not None:
            n0, n1, n2, n3, n4, n5, n6, n7 = noise
            g0 += n0
            g1 += n1
            g2 += n2
            c0 += n3
            c1 += n4
            c2 += n5
            p0 += n6
            p1 += n7
        st = self._step
        if st:
            e0 = _floor(e0 / st) * st
            e1 = _floor(e1 / st) * st
        se, sg, sa, sp = self._sq
        if (e0 * e0 + e1 * e1 < se and g0 * g0 + g1 * g1 + g2 * g2 < sg
                and c0 * c0 + c1 * c1 + c2 * c2 < sa and p0 * p0 + p1 * p1 < sp):
            return (e0, e1, g0, g1, g2, c0, c1, c2, p0, p1)
        # rare: some reading may lie outside its full scale (or is not finite)
        lo, hi = self._lo_list, self._hi_list
        out = [e0, e1, g0, g1, g2, c0, c1, c2, p0, p1]
        for i in range(_N_SLOTS):
            x = out[i]
            if x < lo[i]:
                out[i] = lo[i]
            elif x > hi[i]:
                out[i] = hi[i]
        return tuple(out)

    def _draw_block(self) -> None:
        """Draw the noise of the next ``NOISE_BLOCK`` fault-free samples (see the module doc).

        Same operations, in the same order, as one sample at a time: white noise ``σ·z``;
        gyro ``σ·z + b[k]``; others ``σ·z + 0.0``; ``b[k+1] = b[k] + (σ_w √dt · z + 0.0)``.
        """
        z = self._rng.standard_normal((NOISE_BLOCK, self._n_base))
        sc = self._scale
        noise = z[:, :8] * sc[:8]
        bias = np.empty((NOISE_BLOCK + 1, 3))
        bias[0] = self._bias
        if self._has_walk:
            inc = z[:, 8:11] * sc[8:11]
            inc += 0.0
            bias[1:] = inc
            np.cumsum(bias, axis=0, out=bias)  # sequential: b[k+1] = b[k] + inc[k]
        else:
            bias[1:] = bias[0]
        noise[:, :3] += bias[:NOISE_BLOCK]
        noise[:, 3:] += 0.0
        self._block = np.ascontiguousarray(noise)
        self._rows = None  # made from the block if the Python path needs them
        self._bias_rows = bias
        self._bias = bias[NOISE_BLOCK].tolist()
        self._k = 0

    def _measure_plain(self, t: float, y: np.ndarray) -> dict[str, np.ndarray]:
        """:meth:`measure_vector` without faults: :meth:`sample_values`, written into ``y``."""
        y[:] = self.sample_values(t, y.tolist())
        return {"encoder": y[0:2], "gyro": y[2:5], "accelerometer": y[5:8],
                "pushrim_torque": y[8:10]}

    def _apply_stuck(self, t: float, y: np.ndarray) -> None:
        """Hold the last good value on the axes of every active :class:`Stuck` fault."""
        prev = self._prev if self._prev is not None else y
        self._prev = y.copy()
        for i, (f, s) in enumerate(self._stuck):
            if f.start_s <= t < f.end_s:
                if self._held[i] is None:
                    self._held[i] = prev[s].copy()
                y[s] = self._held[i]
            else:
                self._held[i] = None
