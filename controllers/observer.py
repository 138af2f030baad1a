"""The paper's Kalman observer (SPEC §3) plus a per-wheel (differential) disturbance observer.

Mean axis: the 6-state filter of :mod:`controllers.linear_model`, measurements gyro ωp, encoder
(mean of left and right) and forward specific force a_x, input τf = total drive torque.

Left/right (SPEC §6 needs d per wheel): a 3-state differential observer (ωΔ, θΔ, dΔ) for the
half-difference of the two wheel axes, each wheel modelled as (Jf/2) ω̇ᵢ = −(Bf/2) ωᵢ + τᵢ + dᵢ:

    (Jf/2) ω̇Δ = −(Bf/2) ωΔ + τΔ + dΔ,  θ̇Δ = ωΔ,  ḋΔ = 0,  y = θΔ = (θenc,L − θenc,R)/2

with XΔ = (X_L − X_R)/2. Frame pitch moves both encoders alike, so it cancels in θΔ whatever the
encoder form. Per wheel: dL = df/2 + dΔ, dR = df/2 − dΔ. The chair's yaw inertia is not in this
model (the summary has none); during turning accelerations its difference lands in dΔ.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from controllers.kalman import SteadyStateKalman, TimeVaryingKalman
from controllers.linear_model import (
    ACC,
    D_F,
    D_P,
    ENC,
    ENCODER_FORMS,
    GYRO,
    OMEGA_F,
    OMEGA_P,
    THETA_F,
    THETA_P,
    AxisParameters,
    continuous_model,
    discretize,
    discretize_noise,
)
from controllers.measurements import ENCODER_PITCH_SIGN, Measurements
from wheelchair_env.errors import ConfigError, check_choice, check_range

#: Filter implementations.
FILTER_MODES: tuple[str, ...] = ("steady_state", "time_varying")

_INF = math.inf
_finite = math.isfinite


@dataclass(frozen=True)
class KalmanTuning:
    """Noise levels of the observer, from the sensors and the expected model error.

    Measurement noise R (per sample, standard deviations; R = σ²):

    Attributes:
        gyro_noise_rad_s: σ of the gyro pitch rate, rad/s. Default 0.005: the env's gyro white
            noise (``wheelchair_env.faults``: burst = 10× the default 0.005 rad/s). Kept fixed
            during the t = 10 s burst, as in the paper.
        encoder_counts_per_rev: encoder resolution, counts per wheel revolution; R_enc = q²/12,
            q = 2π/counts (uniform quantisation). Default 1024: the env's default encoder
            (``SensorConfig.encoder_counts_per_rev``), a low-resolution hub encoder as in the paper.
        accel_noise_m_s2: σ of a_x, m/s². Default 0.05: sensor white noise (≈0.02) inflated for
            the linearisation sin θp ≈ θp and seat vibration (paper: larger R_acc → smoother).

    Process noise Qc (continuous white noise driving each state, σ per √s; Qc = σ², discretised
    exactly by Van Loan):

    Attributes:
        omega_p: on ωp, rad/s/√s. Default 0 (dp carries all pitch-axis model error).
        omega_f: on ωf, rad/s/√s. Default 0 (df carries all wheel-axis model error).
        theta_p: on θp, rad/√s. Default 1e-3: lets the accelerometer slowly correct gyro
            integration (paper: small Q_θp → less noise in θ̂p).
        theta_f: on θf, rad/√s. Default 1e-4: wheel slip only (paper: small Q_θf → smooth ω̂f).
        d_p: on dp, N·m/√s. Default 2000: the pitch disturbance holds the gravity torque
            m g l sin φ and the drive-torque reaction, which change by ~100 N·m within ~0.05 s
            during a push; gives a pitch-axis estimator bandwidth of tens of Hz.
        d_f: on df, N·m/√s. Default 300: gravity on a slope changes by m g R sin γ ≈ 26 N·m (5°)
            over a chair length, and the pitch coupling m l R θ̈p during a lift reaches ~100 N·m;
            gives a disturbance-estimate time constant of about 10-20 ms.
        d_diff: on dΔ (differential observer), N·m/√s. Default 150 (half of d_f per wheel).
    """

    gyro_noise_rad_s: float = 0.005
    encoder_counts_per_rev: float = 1024.0
    accel_noise_m_s2: float = 0.05
    omega_p: float = 0.0
    omega_f: float = 0.0
    theta_p: float = 1e-3
    theta_f: float = 1e-4
    d_p: float = 2000.0
    d_f: float = 300.0
    d_diff: float = 150.0

    def __post_init__(self) -> None:
        check_range("gyro_noise_rad_s", self.gyro_noise_rad_s, 0.0, _INF, "rad/s",
                    low_inclusive=False)
        check_range("encoder_counts_per_rev", self.encoder_counts_per_rev, 1.0, _INF)
        check_range("accel_noise_m_s2", self.accel_noise_m_s2, 0.0, _INF, "m/s²",
                    low_inclusive=False)
        for name in ("omega_p", "omega_f", "theta_p", "theta_f", "d_p", "d_f", "d_diff"):
            check_range(name, getattr(self, name), 0.0, _INF)

    @property
    def encoder_variance_rad2(self) -> float:
        """Quantisation variance of one encoder, rad²: q²/12."""
        q = 2.0 * math.pi / self.encoder_counts_per_rev
        return q * q / 12.0

    def measurement_covariance(self) -> np.ndarray:
        """R = diag(σ_gyro², σ_enc,mean², σ_acc²); the mean of two encoders halves the variance."""
        return np.diag([self.gyro_noise_rad_s**2, self.encoder_variance_rad2 / 2.0,
                        self.accel_noise_m_s2**2])

    def process_density(self) -> np.ndarray:
        """Qc = diag(σ²) in state order (ωp, ωf, θp, θf, dp, df)."""
        s = [self.omega_p, self.omega_f, self.theta_p, self.theta_f, self.d_p, self.d_f]
        return np.diag(np.square(s))


@dataclass(frozen=True)
class ObserverParams:
    """Structure of the observer.

    Attributes:
        tuning: noise levels (:class:`KalmanTuning`).
        encoder_form: ``"relative"`` (default; physically honest, y = θf + θp) or ``"paper"``
            (y = θf, the paper's eq. 5).
        mode: ``"steady_state"`` (default, constant DARE gain, fast) or ``"time_varying"``
            (filterpy reference).
        initial_std: σ of the initial estimate for the time-varying filter, state order
            (rad/s, rad/s, rad, rad, N·m, N·m). Default: (0.1, 0.1, 0.05, 0.01, 50, 50), a
            chair at rest whose pitch is first read from the accelerometer.
    """

    tuning: KalmanTuning = field(default_factory=KalmanTuning)
    encoder_form: str = "relative"
    mode: str = "steady_state"
    initial_std: tuple[float, ...] = (0.1, 0.1, 0.05, 0.01, 50.0, 50.0)

    def __post_init__(self) -> None:
        check_choice("encoder_form", self.encoder_form, ENCODER_FORMS)
        check_choice("mode", self.mode, FILTER_MODES)
        if len(self.initial_std) != 6:
            raise ConfigError("initial_std", self.initial_std, "6 values")
        for i, s in enumerate(self.initial_std):
            check_range(f"initial_std[{i}]", s, 0.0, _INF, low_inclusive=False)


def build_discrete_model(params: AxisParameters, tuning: KalmanTuning, encoder_form: str,
                         dt: float):
    """(F, G, H, D, Q, R) of the 6-state observer at period dt (exact discretisation)."""
    A, B, C, D = continuous_model(params, encoder_form)
    F, G = discretize(A, B, dt)
    Q = discretize_noise(A, tuning.process_density(), dt)
    return F, G, C, D, Q, tuning.measurement_covariance()


def build_differential_model(params: AxisParameters, tuning: KalmanTuning, dt: float):
    """(F, G, H, D, Q, R) of the 3-state differential observer (ωΔ, θΔ, dΔ)."""
    j, b = params.wheel_inertia_kgm2 / 2.0, params.wheel_damping_nms / 2.0
    A = np.array([[-b / j, 0.0, 1.0 / j], [1.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    B = np.array([[1.0 / j], [0.0], [0.0]])
    F, G = discretize(A, B, dt)
    Qc = np.diag([0.0, tuning.theta_f**2, tuning.d_diff**2])
    Q = discretize_noise(A, Qc, dt)
    H = np.array([[0.0, 1.0, 0.0]])
    R = np.array([[tuning.encoder_variance_rad2 / 2.0]])
    return F, G, H, np.zeros((1, 1)), Q, R


class KalmanObserver:
    """Estimates (ωp, ωf, θp, θf, dp, df) and the per-wheel disturbances (SPEC §3, §6).

    Call :meth:`reset`, then :meth:`step` once per control period with that period's sample and
    the torques applied during the period that just ended.

    The estimates are plain float attributes, rewritten by every step (the controllers read
    them every period). In the steady-state mode both recursions are written out on Python
    floats (:meth:`step_values`); ``mean_filter`` and ``diff_filter`` then hold the models and
    gains (their own state is not advanced). The time-varying mode steps the filterpy filters.

    Args:
        params: :class:`ObserverParams`.

    Attributes:
        omega_p: ω̂p, rad/s, + nose-up.
        omega_f: ω̂f, rad/s, + forward.
        theta_p: θ̂p, rad, + nose-up, from the horizon.
        theta_f: θ̂f, rad, + forward (absolute wheel angle: vf = R ω̂f).
        d_p: d̂p, N·m.
        d_f: d̂f, N·m, + forward (negative when gravity pulls back uphill).
        omega_diff: ω̂Δ = (ω̂L − ω̂R)/2, rad/s.
        theta_diff: θ̂Δ = (θ̂L − θ̂R)/2, rad.
        d_diff: d̂Δ = (d̂L − d̂R)/2, N·m.
    """

    def __init__(self, params: ObserverParams | None = None) -> None:
        self.params = params if params is not None else ObserverParams()
        self.mean_filter: SteadyStateKalman | TimeVaryingKalman | None = None
        self.diff_filter: SteadyStateKalman | TimeVaryingKalman | None = None
        self._started = False
        self._g = 9.81
        self._enc_pitch = 0.0
        self._mean_coef: tuple[float, ...] | None = None
        self._mean_gains: dict[int, tuple[float, ...]] = {}
        self._mean_gain: tuple[float, ...] = ()
        self._diff_coef: tuple[float, ...] | None = None
        self._diff_gain: tuple[float, ...] = ()
        self._valid = _ALL_VALID
        self._set_state([0.0] * 6, [0.0] * 3)

    def reset(self, chair, dt: float) -> None:
        """Build both filters for ``chair`` (a ChairSummary) at control period ``dt`` (s)."""
        p = self.params
        axis = AxisParameters.from_chair(chair)
        self._g = axis.gravity_m_s2
        self._enc_pitch = ENCODER_PITCH_SIGN if p.encoder_form == "relative" else 0.0
        mean = build_discrete_model(axis, p.tuning, p.encoder_form, dt)
        diff = build_differential_model(axis, p.tuning, dt)
        self._mean_coef = self._diff_coef = None
        if p.mode == "steady_state":
            self.mean_filter = SteadyStateKalman(*mean)
            self.diff_filter = SteadyStateKalman(*diff)
            self._mean_coef, self._mean_gains = _written_out(self.mean_filter, *_MEAN_PATTERN)
            self._mean_gain = self._mean_gains[_ALL_VALID]
            self._diff_coef, diff_gains = _written_out(self.diff_filter, *_DIFF_PATTERN)
            self._diff_gain = diff_gains[1]
        else:
            p0 = np.diag(np.square(p.initial_std))
            s = p.initial_std
            self.mean_filter = TimeVaryingKalman(*mean, P0=p0)
            self.diff_filter = TimeVaryingKalman(
                *diff, P0=np.diag(np.square([s[OMEGA_F], s[THETA_F], s[D_F] / 2.0])))
        self._started = False
        self._valid = _ALL_VALID
        self._set_state([0.0] * 6, [0.0] * 3)

    def _set_state(self, x, xd) -> None:
        """Store the mean state x (6, state order) and the differential state xd (3)."""
        (self.omega_p, self.omega_f, self.theta_p, self.theta_f, self.d_p,
         self.d_f) = x
        self.omega_diff, self.theta_diff, self.d_diff = xd

    def step(self, m: Measurements, torque_total: float, torque_diff: float) -> None:
        """Advance both filters by one period.

        Args:
            m: this period's measurements (NaN = missing).
            torque_total: τf applied during the period that just ended, N·m (+ forward),
                both wheels, human + motor.
            torque_diff: τΔ = (τL − τR)/2 over the same period, N·m.
        """
        self.step_values(m.gyro_pitch_rate, m.encoder[0], m.encoder[1], m.accel_forward,
                         torque_total, torque_diff)

    def step_values(self, gyro_pitch_rate: float, encoder_left: float, encoder_right: float,
                    accel_forward: float, torque_total: float, torque_diff: float) -> None:
        """:meth:`step` on plain floats (the hot path of :class:`PaperController`).

        Steady-state mode, mean axis (state indices of :mod:`controllers.linear_model`; the
        zeros of F, G, H, D that the sums leave out are checked when the filter is built,
        :data:`_MEAN_PATTERN`): the prior x⁻ = F x + G u is, block by block (pitch axis
        ωp, θp, dp and wheel axis ωf, θf, df are uncoupled in eq. 2; angles integrate and the
        disturbances are random walks, so F₂₂ = F₃₃ = F₄₄ = F₅₅ = 1 exactly),

            ωp⁻ = F₀₀ ωp + F₀₄ dp                θp⁻ = F₂₀ ωp + θp + F₂₄ dp
            ωf⁻ = F₁₁ ωf + F₁₅ df + G₁ u         θf⁻ = F₃₁ ωf + θf + F₃₅ df + G₃ u
            dp⁻ = dp                             df⁻ = df

        the innovation ν = z − H x⁻ − D u (eq. 5: gyro ωp; encoder θf + s·θp; a_x from ωf, θp,
        df and u; H₀₀ = H₁₃ = 1), and x = x⁻ + K ν with the steady-state gain of the valid
        channels (a missing channel has ν = 0 and a zero gain column). Differential axis
        (ωΔ, θΔ, dΔ): the same with ωΔ⁻ = F₀₀ ωΔ + F₀₂ dΔ + G₀ u,
        θΔ⁻ = F₁₀ ωΔ + θΔ + F₁₂ dΔ + G₁ u, dΔ⁻ = dΔ and ν = θΔ,meas − θΔ⁻ (H = (0, 1, 0),
        D = 0). The unit entries are checked to be exactly 1 when the filter is built, so
        leaving their products out changes no bit. Same algebra as
        :meth:`SteadyStateKalman.step`, to round-off (summation order).

        Args:
            gyro_pitch_rate: ωp from the gyro, rad/s (NaN = missing).
            encoder_left: left encoder, rad, relative to the frame (NaN = missing).
            encoder_right: right encoder, rad (NaN = missing).
            accel_forward: a_x, m/s² (NaN = missing).
            torque_total: τf over the period that just ended, N·m.
            torque_diff: τΔ over the same period, N·m.
        """
        enc_mean = 0.5 * (encoder_left + encoder_right)
        enc_diff = 0.5 * (encoder_left - encoder_right)
        if not self._started:
            self._initialise(gyro_pitch_rate, accel_forward, enc_mean, enc_diff)
            return
        coef = self._mean_coef
        if coef is None:  # time-varying reference (filterpy)
            self._set_state(
                self.mean_filter.step_values(torque_total,
                                             (gyro_pitch_rate, enc_mean, accel_forward)),
                self.diff_filter.step_values(torque_diff, (enc_diff,)))
            self._valid = self.mean_filter.valid_mask
            return
        u = torque_total
        f00, f04, f11, f15, f20, f24, f31, f35, g1, g3, h12, h21, h22, h25, d2 = coef
        wp, wf, tp, dp, df = self.omega_p, self.omega_f, self.theta_p, self.d_p, self.d_f
        # prior x⁻ = F x + G u (dp⁻ = dp, df⁻ = df)
        tp = f20 * wp + tp + f24 * dp
        tf = f31 * wf + self.theta_f + f35 * df + g3 * u
        wp = f00 * wp + f04 * dp
        wf = f11 * wf + f15 * df + g1 * u
        # innovation ν = z − H x⁻ − D u
        n0 = gyro_pitch_rate - wp
        n1 = enc_mean - (h12 * tp + tf)
        n2 = accel_forward - (h21 * wf + h22 * tp + h25 * df + d2 * u)
        s = gyro_pitch_rate + enc_mean + accel_forward
        if s - s == 0.0:  # every channel finite (NaN, inf − inf compare unequal)
            self._valid = _ALL_VALID
            gains = self._mean_gain
        else:
            mask = (_finite(gyro_pitch_rate) << GYRO | _finite(enc_mean) << ENC
                    | _finite(accel_forward) << ACC)
            self._valid = mask
            gains = self._mean_gains[mask]
            n0 = n0 if mask >> GYRO & 1 else 0.0
            n1 = n1 if mask >> ENC & 1 else 0.0
            n2 = n2 if mask >> ACC & 1 else 0.0
        (k00, k01, k02, k10, k11, k12, k20, k21, k22, k30, k31, k32, k40, k41, k42,
         k50, k51, k52) = gains
        self.omega_p = wp + k00 * n0 + k01 * n1 + k02 * n2
        self.omega_f = wf + k10 * n0 + k11 * n1 + k12 * n2
        self.theta_p = tp + k20 * n0 + k21 * n1 + k22 * n2
        self.theta_f = tf + k30 * n0 + k31 * n1 + k32 * n2
        self.d_p = dp + k40 * n0 + k41 * n1 + k42 * n2
        self.d_f = df + k50 * n0 + k51 * n1 + k52 * n2
        # differential axis
        u = torque_diff
        c00, c02, c10, c12, e0, e1 = self._diff_coef
        w, d = self.omega_diff, self.d_diff
        th = c10 * w + self.theta_diff + c12 * d + e1 * u  # dΔ⁻ = dΔ
        w = c00 * w + c02 * d + e0 * u
        n = enc_diff - th
        if enc_diff - enc_diff == 0.0:  # encoders finite
            kw, kt, kd = self._diff_gain
            self.omega_diff = w + kw * n
            self.theta_diff = th + kt * n
            self.d_diff = d + kd * n
        else:  # encoder missing: predict only
            self.omega_diff, self.theta_diff, self.d_diff = w, th, d

    def _initialise(self, gyro: float, accel: float, enc_mean: float, enc_diff: float) -> None:
        """First sample: pitch from the accelerometer (chair assumed at rest), θf from it."""
        x0 = np.zeros(6)
        if math.isfinite(accel):
            x0[THETA_P] = math.asin(max(-1.0, min(1.0, accel / self._g)))
        if math.isfinite(gyro):
            x0[OMEGA_P] = gyro
        if math.isfinite(enc_mean):
            x0[THETA_F] = enc_mean - self._enc_pitch * x0[THETA_P]
        xd0 = np.array([0.0, enc_diff if math.isfinite(enc_diff) else 0.0, 0.0])
        self.mean_filter.initialise(x0)
        self.diff_filter.initialise(xd0)
        self._set_state(x0.tolist(), xd0.tolist())
        self._started = True

    # ---- estimates -----------------------------------------------------------------------
    @property
    def state(self) -> np.ndarray:
        """(ωp, ωf, θp, θf, dp, df): rad/s, rad/s, rad, rad, N·m, N·m (a copy)."""
        return np.array([self.omega_p, self.omega_f, self.theta_p, self.theta_f, self.d_p,
                         self.d_f])

    @property
    def d_wheels(self) -> tuple[float, float]:
        """(d̂L, d̂R) = (d̂f/2 + d̂Δ, d̂f/2 − d̂Δ), N·m."""
        half, dd = 0.5 * self.d_f, self.d_diff
        return half + dd, half - dd

    @property
    def missing(self) -> tuple[bool, bool, bool]:
        """Whether (gyro, encoder, accelerometer) was missing at the last step."""
        mask = self._valid if self._started else _ALL_VALID
        return (not mask >> GYRO & 1, not mask >> ENC & 1, not mask >> ACC & 1)


#: Every mean-axis channel valid (bits GYRO, ENC, ACC).
_ALL_VALID = (1 << GYRO) | (1 << ENC) | (1 << ACC)

#: Entries of (F, G, H, D) that :meth:`KalmanObserver.step_values` writes out: first those it
#: multiplies, in the order of its coefficient tuple, then those it takes as exactly 1 (left out
#: of the products); every other entry must be exactly 0 (all checked by :func:`_written_out`).
#: Mean axis: eq. 2 and 5 (the pitch and wheel axes meet only in the encoder and a_x rows).
_MEAN_PATTERN = (
    (("F", OMEGA_P, OMEGA_P), ("F", OMEGA_P, D_P), ("F", OMEGA_F, OMEGA_F), ("F", OMEGA_F, D_F),
     ("F", THETA_P, OMEGA_P), ("F", THETA_P, D_P), ("F", THETA_F, OMEGA_F), ("F", THETA_F, D_F),
     ("G", OMEGA_F, 0), ("G", THETA_F, 0), ("H", ENC, THETA_P), ("H", ACC, OMEGA_F),
     ("H", ACC, THETA_P), ("H", ACC, D_F), ("D", ACC, 0)),
    (("F", THETA_P, THETA_P), ("F", THETA_F, THETA_F), ("F", D_P, D_P), ("F", D_F, D_F),
     ("H", GYRO, OMEGA_P), ("H", ENC, THETA_F)))
#: Differential axis (ωΔ, θΔ, dΔ) of :func:`build_differential_model`, y = θΔ.
_DIFF_PATTERN = (
    (("F", 0, 0), ("F", 0, 2), ("F", 1, 0), ("F", 1, 2), ("G", 0, 0), ("G", 1, 0)),
    (("F", 1, 1), ("F", 2, 2), ("H", 0, 1)))


def _written_out(kf: SteadyStateKalman, products, ones) -> tuple[tuple[float, ...],
                                                                dict[int, tuple[float, ...]]]:
    """Coefficients ``products`` from the filter's (F, G, H, D), and its gains per valid-channel
    mask as row-major tuples, for the written-out recursion of :meth:`KalmanObserver.step_values`.

    Raises:
        ValueError: when an entry of ``ones`` is not exactly 1, or an entry outside both lists
            is not exactly 0 (the model changed and the written-out sums would be wrong).
    """
    mats = {"F": np.array(kf.F), "G": kf.G.reshape(kf.n, 1), "H": np.array(kf.H),
            "D": kf.D.reshape(kf.nz, 1)}
    rest = {k: m.copy() for k, m in mats.items()}
    coef = []
    for name, i, j in products:
        coef.append(float(mats[name][i, j]))
        rest[name][i, j] = 0.0
    for name, i, j in ones:
        if mats[name][i, j] != 1.0:
            raise ValueError(f"observer model: {name}[{i}, {j}] = {mats[name][i, j]!r}, "
                             "written out as exactly 1")
        rest[name][i, j] = 0.0
    for name, m in rest.items():
        if np.any(m != 0.0):
            raise ValueError(f"observer model: {name} has entries outside the written-out "
                             f"pattern at {np.argwhere(m != 0.0).tolist()}")
    gains = {mask: tuple(K.ravel().tolist()) for mask, K in kf.gains.items()}
    return tuple(coef), gains
