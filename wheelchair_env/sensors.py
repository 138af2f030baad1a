"""Sensor realism: encoder quantisation, MEMS gyro/accelerometer noise and bias, push-rim torque
noise, saturation and injected faults, for a batch of N chairs (pure numpy, no MuJoCo import).

The batch core computes the ground truth of every chair from MuJoCo each control step as an
(N, 10) array (encoder 2, gyro 3, accelerometer 3, push-rim torque 2) and calls
:meth:`SensorBatch.measure`; the (N, 10) readings are the observation. MuJoCo's XML ``noise``
attribute does nothing, so all realism lives here, seeded from each chair's generator.

Per-sample pipeline (the order is part of the contract):

1. truth;
2. gyro bias: initial bias drawn at :meth:`SensorBatch.reset` plus a random walk
   ``b[k+1] = b[k] + σ_w √dt · N(0, 1)`` (the sample at ``t = k·dt`` carries ``b[k]``, so
   ``Var(b[k] − b[0]) = σ_w² · k·dt``);
3. white Gaussian noise on gyro, accelerometer and push-rim torque (none on the encoder);
4. additive faults (:class:`~wheelchair_env.faults.BiasStep`,
   :class:`~wheelchair_env.faults.NoiseBurst`) in the order listed in ``SensorConfig.faults``;
5. encoder quantisation ``count = floor(angle / step)``, ``reading = count · step``;
6. saturation: every reading is clipped to its full scale (:func:`observation_bounds`);
7. :class:`~wheelchair_env.faults.Stuck`, then :class:`~wheelchair_env.faults.Dropout` (NaN).

Each chair draws its noise from its own generator. A chair without faults draws
:data:`NOISE_BLOCK` samples at once (``rng.standard_normal((NOISE_BLOCK, n))``, n = 8 white
noises, plus 3 bias-walk increments where σ_w > 0; nothing where every std is zero) when its
first sample of the block is measured, and sums the bias walk over the block (``cumsum``):
the same numbers, by the same floating-point operations, as ``NOISE_BLOCK`` single draws of n.
A chair with faults draws each sample's numbers in one ``rng.standard_normal(n)``, n counting
one more per axis of each :class:`NoiseBurst` active at that sample. :meth:`SensorBatch.reset`
discards a block. A chair's readings are thus a function of its configuration, its generator
and its truth alone, bit for bit, whatever the batch around it. Without faults the generator
runs up to ``NOISE_BLOCK`` samples ahead: anything else drawing from it during an episode gets
later numbers than with per-sample draws; runs stay deterministic per seed.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from wheelchair_core.errors import ConfigError, check_range
from wheelchair_env.faults import (
    CHANNEL_SIZES,
    CHANNELS,
    BiasStep,
    Dropout,
    Fault,
    NoiseBurst,
    Stuck,
)

#: Samples whose noise a chair without faults draws at once (64 kB of floats per chair; the
#: draw costs ≈ 1 ms and is spread over 1 s of 1 kHz samples).
NOISE_BLOCK = 1024

#: Standard gravity, m/s² (ISO 80000-3), used only to express the accelerometer full scale in g.
STANDARD_GRAVITY_M_S2 = 9.80665

#: Number of readings of one chair: encoder 0:2, gyro 2:5, accelerometer 5:8, push-rim 8:10.
N_READINGS = 10

_OFFSET: dict[str, int] = {}
_n = 0
for _name in CHANNELS:
    _OFFSET[_name] = _n
    _n += CHANNEL_SIZES[_name]
del _n, _name
#: Column slice of each channel in the (N, 10) readings.
CHANNEL_SLICES: dict[str, slice] = {
    name: slice(_OFFSET[name], _OFFSET[name] + CHANNEL_SIZES[name]) for name in CHANNELS}


@dataclass(frozen=True, slots=True)
class TrueSignals:
    """Ground truth of one chair at one control step (the single-chair :class:`SensorSuite`).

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


class _ChairFaults:
    """One chair's faults, compiled to column slices, and the state a Stuck fault keeps."""

    def __init__(self, faults: Sequence[Fault]) -> None:
        self.additive: list[tuple[Fault, slice]] = []
        self.stuck: list[tuple[Fault, slice]] = []
        self.dropout: list[tuple[Fault, slice]] = []
        for f in faults:
            if isinstance(f, BiasStep | NoiseBurst):
                self.additive.append((f, _slot(f)))
            elif isinstance(f, Stuck):
                self.stuck.append((f, _slot(f)))
            elif isinstance(f, Dropout):
                self.dropout.append((f, _slot(f)))
            else:
                raise ConfigError("faults", f, "BiasStep, NoiseBurst, Stuck or Dropout")
        self.held: list[np.ndarray | None] = [None] * len(self.stuck)
        self.prev: np.ndarray | None = None  # the last reading, for Stuck

    def reset(self) -> None:
        self.held = [None] * len(self.stuck)
        self.prev = None

    def burst_draws(self, t: float) -> int:
        """How many extra standard normal draws the NoiseBurst faults active at ``t`` take."""
        return sum(s.stop - s.start for f, s in self.additive
                   if isinstance(f, NoiseBurst) and f.start_s <= t < f.end_s)

    def additive_faults(self, t: float, y: np.ndarray, z: np.ndarray) -> None:
        """Step 4: add the active BiasStep and NoiseBurst faults to the readings ``y`` (10,);
        ``z``: the standard normal draws of the active bursts, in their order."""
        k = 0
        for f, s in self.additive:
            if f.start_s <= t < f.end_s:
                if isinstance(f, NoiseBurst):
                    m = s.stop - s.start
                    y[s] += f.std * z[k:k + m]
                    k += m
                else:
                    y[s] += f.bias

    def holding_faults(self, t: float, y: np.ndarray) -> None:
        """Step 7: Stuck, then Dropout, on the saturated readings ``y`` (10,)."""
        if self.stuck:
            prev = self.prev if self.prev is not None else y
            self.prev = y.copy()
            for i, (f, s) in enumerate(self.stuck):
                if f.start_s <= t < f.end_s:
                    if self.held[i] is None:
                        self.held[i] = prev[s].copy()
                    y[s] = self.held[i]
                else:
                    self.held[i] = None
        for f, s in self.dropout:
            if f.start_s <= t < f.end_s:
                y[s] = np.nan


class SensorBatch:
    """Turns the truth of N chairs, (N, 10), into noisy, quantised, saturated, possibly faulty
    readings, (N, 10); every chair has its own configuration and generator.

    Call :meth:`reset` for a chair at each of its episode starts, then :meth:`measure` once per
    control period ``dt`` for the chairs that step (each chair's bias random walk advances one
    ``dt`` per sample it takes).

    Args:
        configs: one :class:`SensorConfig` per chair.
        dt: control period, s (> 0).

    Raises:
        ConfigError: a config that is not a SensorConfig, or ``dt`` ≤ 0.
    """

    def __init__(self, configs: Sequence[SensorConfig], dt: float) -> None:
        configs = tuple(configs)
        if not configs:
            raise ConfigError("configs", configs, "at least one SensorConfig")
        for i, c in enumerate(configs):
            if not isinstance(c, SensorConfig):
                raise ConfigError(f"configs[{i}]", c, "a SensorConfig")
        _check_pos("dt", dt, "s")
        self._configs = configs
        self._dt = float(dt)
        n = len(configs)
        self._lo = np.empty((n, N_READINGS))
        self._hi = np.empty((n, N_READINGS))
        self._step = np.zeros((n, 1))  # encoder step, rad (1 where not quantised: unused)
        self._quantised = np.zeros((n, 1), dtype=bool)
        # per chair: white-noise scale of slots 2:10, bias-walk scale, initial bias std
        self._scale = np.zeros((n, 8))
        self._walk = np.zeros(n)
        self._init_bias_std = np.zeros(n)
        self._faults: list[_ChairFaults] = []
        for i, c in enumerate(configs):
            bounds = observation_bounds(c)
            self._lo[i] = np.concatenate([low for low, _ in bounds.values()])
            self._hi[i] = np.concatenate([high for _, high in bounds.values()])
            self._quantised[i] = c.encoder_step_rad > 0.0
            self._step[i] = c.encoder_step_rad if c.encoder_step_rad > 0.0 else 1.0
            self._scale[i] = [c.gyro_noise_std_rad_s] * 3 + [c.accel_noise_std_m_s2] * 3 + [
                c.pushrim_noise_std_nm] * 2
            self._walk[i] = float(c.gyro_bias_walk_rad_s_sqrt_s) * math.sqrt(self._dt)
            self._init_bias_std[i] = c.gyro_initial_bias_std_rad_s
            self._faults.append(_ChairFaults(c.faults))
        self._faulty = [i for i, f in enumerate(self._faults)
                        if f.additive or f.stuck or f.dropout]
        # base draws of one sample: 8 white noises (+ 3 bias-walk increments); none at all
        # when every std is zero (zero-std slots of a partly noisy config draw and add 0.0)
        self._n_base = [0 if not (self._scale[i].any() or self._walk[i] > 0.0
                                  or self._init_bias_std[i] > 0.0)
                        else 8 + 3 * (self._walk[i] > 0.0) for i in range(n)]
        self._per_sample = np.zeros(n, dtype=bool)
        self._per_sample[self._faulty] = True
        self._any_quantised = bool(self._quantised.any())
        self._all_quantised = bool(self._quantised.all())
        self._advance = np.where(self._per_sample, 0, 1)  # rows a sample moves on
        # the noise of each chair's next samples: rows of the 8 additive noises of slots 2:10
        # (gyro white noise + bias b[k], accelerometer, push rim), the bias of each row (+ one
        # after), the next row to use; a chair with faults uses row 0, drawn per sample
        self._noise = np.zeros((n, NOISE_BLOCK, 8))
        self._bias = np.zeros((n, NOISE_BLOCK + 1, 3))
        self._row = np.full(n, NOISE_BLOCK, dtype=np.intp)  # each chair draws at reset
        self._rngs: list[np.random.Generator | None] = [None] * n
        self._all = np.arange(n)

    @property
    def n(self) -> int:
        """Number of chairs."""
        return len(self._configs)

    @property
    def configs(self) -> tuple[SensorConfig, ...]:
        """The configuration of each chair (read-only)."""
        return self._configs

    @property
    def dt(self) -> float:
        """Control period, s."""
        return self._dt

    @property
    def low(self) -> np.ndarray:
        """(N, 10) lower full scale of every reading (a copy)."""
        return self._lo.copy()

    @property
    def high(self) -> np.ndarray:
        """(N, 10) upper full scale of every reading (a copy)."""
        return self._hi.copy()

    @property
    def gyro_bias_rad_s(self) -> np.ndarray:
        """(N, 3) copy of each chair's intrinsic gyro bias (frame axes) for its next sample,
        rad/s; ground truth for tests, never part of the observation."""
        return self._bias[self._all, self._row].copy()

    def reset(self, i: int, rng: np.random.Generator) -> None:
        """Start chair ``i``'s episode: draw its initial gyro bias and clear its fault state.

        Args:
            i: the chair, 0 ≤ i < N.
            rng: the chair's only source of randomness from now on.
        """
        if not isinstance(rng, np.random.Generator):
            raise TypeError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
        self._rngs[i] = rng
        bias = np.zeros(3)
        if self._init_bias_std[i] > 0.0:
            bias = self._init_bias_std[i] * rng.standard_normal(3)
        row = 0 if self._per_sample[i] else NOISE_BLOCK  # a block is drawn at the next sample
        self._row[i] = row
        self._bias[i, row] = bias  # b[0]
        self._faults[i].reset()

    def measure(self, t: np.ndarray, truth: np.ndarray,
                chairs: np.ndarray | None = None) -> np.ndarray:
        """Readings of one sample of the chairs ``chairs`` (all when None).

        Args:
            t: (n,) simulation time of each chair, s (for the fault windows only).
            truth: (n, 10) float64 ground truth (encoder, gyro, accelerometer, push rim).
            chairs: (n,) indices of the chairs measured, ascending, or None for all N.

        Returns:
            New (n, 10) float64 readings; NaN marks a dropped-out axis.

        Raises:
            RuntimeError: a chair measured before its :meth:`reset`.
        """
        every = chairs is None
        idx = self._all if every else chairs
        rows = self._row[idx]  # each chair's next row of noise (a copy)
        due = rows == NOISE_BLOCK
        if due.any():
            for j in np.flatnonzero(due).tolist():
                self._draw_block(int(idx[j]))
            rows = self._row[idx]
        pos: dict[int, int] = {}
        bursts: dict[int, np.ndarray] = {}
        if self._faulty:
            pos = ({i: i for i in self._faulty} if every else
                   {int(c): j for j, c in enumerate(idx.tolist()) if self._per_sample[c]})
            for i, j in pos.items():
                bursts[i] = self._draw_sample(i, float(t[j]))
        y = np.array(truth, dtype=np.float64)
        y[:, 2:] += self._noise[idx, rows]
        # the next row: one on, or row 0 again for a chair drawing per sample
        self._row[idx] = rows + self._advance[idx]
        for i, j in pos.items():
            self._faults[i].additive_faults(float(t[j]), y[j], bursts[i])
        if self._any_quantised:
            # count = ⌊angle / step⌋, reading = count · step
            step = self._step if every else self._step[idx]
            enc = y[:, :2]
            if self._all_quantised:
                np.multiply(np.floor(np.divide(enc, step, out=enc), out=enc), step, out=enc)
            else:
                q = np.floor(enc / step) * step
                y[:, :2] = np.where(self._quantised if every else self._quantised[idx], q, enc)
        lo, hi = (self._lo, self._hi) if every else (self._lo[idx], self._hi[idx])
        np.minimum(np.maximum(y, lo, out=y), hi, out=y)  # saturation
        for i, j in pos.items():
            self._faults[i].holding_faults(float(t[j]), y[j])
        return y

    def _rng(self, i: int) -> np.random.Generator:
        rng = self._rngs[i]
        if rng is None:
            raise RuntimeError(f"SensorBatch.measure of chair {i} before reset(i, rng)")
        return rng

    def _draw_sample(self, i: int, t: float) -> np.ndarray:
        """Draw the numbers of chair ``i``'s sample at ``t`` (a chair with faults) in one call:
        its noise row 0 and next bias set; returns the active bursts' draws."""
        nb = self._n_base[i]
        n = nb + self._faults[i].burst_draws(t)
        if not n:
            return np.zeros(0)
        z = self._rng(i).standard_normal(n)
        if nb:
            bias = self._bias[i, 0]
            noise = z[:8] * self._scale[i]
            noise[:3] += bias  # gyro bias b[k] onto the gyro noise
            noise[3:] += 0.0
            self._noise[i, 0] = noise
            if nb > 8:
                bias += z[8:11] * self._walk[i] + 0.0  # b[k+1] = b[k] + σ_w √dt N(0, 1)
        return z[nb:]

    def _draw_block(self, i: int) -> None:
        """Draw the noise of chair ``i``'s next ``NOISE_BLOCK`` samples (see the module doc):
        white noise ``σ·z``, gyro ``σ·z + b[k]``, ``b[k+1] = b[k] + (σ_w √dt · z + 0.0)``."""
        rng = self._rng(i)
        self._row[i] = 0
        bias = self._bias[i]
        bias[0] = bias[NOISE_BLOCK]
        nb = self._n_base[i]
        if not nb:
            bias[1:] = bias[0]
            return
        z = rng.standard_normal((NOISE_BLOCK, nb))
        noise = z[:, :8] * self._scale[i]
        if nb > 8:
            inc = z[:, 8:11] * self._walk[i]
            inc += 0.0
            bias[1:] = inc
            np.cumsum(bias, axis=0, out=bias)  # sequential: b[k+1] = b[k] + inc[k]
        else:
            bias[1:] = bias[0]
        noise[:, :3] += bias[:NOISE_BLOCK]
        noise[:, 3:] += 0.0
        self._noise[i] = noise


class SensorSuite:
    """The sensors of one chair: a :class:`SensorBatch` of one, with per-channel readings.

    Call :meth:`reset` with the chair's generator at every episode start, then :meth:`measure`
    once per control period ``dt``.

    Args:
        config: the sensor configuration.
        dt: control period, s (> 0).
    """

    def __init__(self, config: SensorConfig, dt: float) -> None:
        if not isinstance(config, SensorConfig):
            raise ConfigError("config", config, "a SensorConfig")
        self._batch = SensorBatch((config,), dt)
        self._t = np.zeros(1)

    @property
    def config(self) -> SensorConfig:
        """The configuration (read-only)."""
        return self._batch.configs[0]

    @property
    def dt(self) -> float:
        """Control period, s."""
        return self._batch.dt

    @property
    def gyro_bias_rad_s(self) -> np.ndarray:
        """(3,) copy of the intrinsic gyro bias for the next sample, rad/s (ground truth)."""
        return self._batch.gyro_bias_rad_s[0]

    def bounds(self) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """Observation bounds per channel; see :func:`observation_bounds`."""
        return observation_bounds(self.config)

    def reset(self, rng: np.random.Generator) -> None:
        """Start an episode: draw the initial gyro bias and clear the fault state."""
        self._batch.reset(0, rng)

    def measure(self, t: float, truth: TrueSignals) -> dict[str, np.ndarray]:
        """Readings of one sample at time ``t``, s.

        Returns:
            ``{"encoder": (2,) rad, "gyro": (3,) rad/s, "accelerometer": (3,) m/s²,
            "pushrim_torque": (2,) N·m}``, float64 views of one new array. NaN marks a
            dropped-out axis.

        Raises:
            ValueError: truth arrays of the wrong shapes.
            RuntimeError: called before :meth:`reset`.
        """
        y = np.concatenate(
            (truth.encoder_rad, truth.gyro_rad_s, truth.accel_m_s2, truth.pushrim_torque_nm))
        if y.shape != (N_READINGS,):
            raise ValueError(f"TrueSignals arrays must have shapes (2,), (3,), (3,), (2,); "
                             f"got {y.shape[0]} values in total")
        self._t[0] = t
        out = self._batch.measure(self._t, y[None, :])[0]
        return {name: out[s] for name, s in CHANNEL_SLICES.items()}
