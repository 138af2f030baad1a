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

from controllers.batch_math import as_chairs, per_chair
from controllers.kalman import SteadyStateKalman, TimeVaryingKalman
from controllers.linear_model import (
    D_F,
    D_P,
    ENCODER_FORMS,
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
from wheelchair_core.errors import ConfigError, check_choice, check_range

#: Filter implementations.
FILTER_MODES: tuple[str, ...] = ("steady_state", "time_varying")

_INF = math.inf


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
        mode: ``"steady_state"`` (default, constant DARE gain per missing-channel mask, all
            chairs at once) or ``"time_varying"`` (filterpy reference, one filter per chair).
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


def axis_torques(torques: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """(τf, τΔ) = (τL + τR, (τL − τR)/2) of the wheels' torques, N·m.

    Args:
        torques: (N, 2) (left, right), N·m, + forward.
        out: optional batch-last (2, N) array to write into.

    Returns:
        batch-last (2, N): τf in row 0, τΔ in row 1.
    """
    wheels = torques.T
    out = np.empty(wheels.shape) if out is None else out
    np.add(wheels[0], wheels[1], out=out[0])
    np.subtract(wheels[0], wheels[1], out=out[1])
    np.multiply(out[1], 0.5, out=out[1])
    return out


class KalmanObserver:
    """Estimates (ωp, ωf, θp, θf, dp, df) and the per-wheel disturbances (SPEC §3, §6).

    Call :meth:`reset` with one chair or a sequence of N chairs, then :meth:`update` (or
    :meth:`step`) once per control period with that period's sample and the torques applied
    during the period that just ended.

    In the steady-state mode both axes run as one
    :class:`~controllers.kalman.SteadyStateKalman` over the batch (``filter``,
    :meth:`~controllers.kalman.SteadyStateKalman.stacked`: the mean axis's 6 states, inputs
    and channels, then the differential axis's 3; each chair its own F, G, H, D and gains, each
    axis's from its own Riccati equation); in the time-varying mode ``mean_filter`` and
    ``diff_filter`` are tuples of one filterpy filter per chair (and ``filter`` is None).

    Args:
        params: :class:`ObserverParams`.

    Attributes (floats after an unbatched reset, arrays of shape (N,) after a batched one):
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
        self.filter: SteadyStateKalman | None = None
        self.mean_filter: tuple[TimeVaryingKalman, ...] | None = None
        self.diff_filter: tuple[TimeVaryingKalman, ...] | None = None
        self.batched = False
        self.n_chairs = 1
        self._started = False
        self._g = np.full(1, 9.81)
        self._enc_pitch = 0.0
        self._start(1)

    def _start(self, n: int) -> None:
        """Estimates at zero and every channel valid, for n chairs."""
        # batch-last, as the filters keep them (controllers.batch_math): row j holds state j of
        # every chair: the mean states (linear_model's order), then (ωΔ, θΔ, dΔ)
        self._x = np.zeros((9, n))
        self._valid = np.ones((3, n), dtype=bool)  # (gyro, encoder, accelerometer) valid
        # the step's inputs, batch-last: (τf, τΔ, gyro ωp, encoder mean, a_x, encoder θΔ),
        # the filter's own input rows in the steady-state mode
        inputs = self.filter.inputs if self.filter is not None else np.zeros((6, n))
        self._inputs = inputs
        self._rows = tuple(inputs)
        self._halves = inputs[3::2]  # encoder mean and θΔ: half-sum and half-difference

    def reset(self, chair, dt: float) -> None:
        """Build both filters for ``chair`` (a ChairSummary, or a sequence of N) at control
        period ``dt`` (s)."""
        p = self.params
        chairs, self.batched = as_chairs(chair)
        n = self.n_chairs = len(chairs)
        axes = [AxisParameters.from_chair(c) for c in chairs]
        self._g = per_chair(chairs, "gravity_m_s2")
        self._enc_pitch = ENCODER_PITCH_SIGN if p.encoder_form == "relative" else 0.0
        mean = [build_discrete_model(a, p.tuning, p.encoder_form, dt) for a in axes]
        diff = [build_differential_model(a, p.tuning, dt) for a in axes]
        if p.mode == "steady_state":
            self.filter = SteadyStateKalman.stacked(
                [tuple(np.array(m) for m in zip(*model, strict=True)) for model in (mean, diff)])
            self.mean_filter = self.diff_filter = None
        else:
            s = p.initial_std
            p0 = np.diag(np.square(s))
            p0_diff = np.diag(np.square([s[OMEGA_F], s[THETA_F], s[D_F] / 2.0]))
            self.filter = None
            self.mean_filter = tuple(TimeVaryingKalman(*m, P0=p0) for m in mean)
            self.diff_filter = tuple(TimeVaryingKalman(*m, P0=p0_diff) for m in diff)
        self._started = False
        self._start(n)

    def step(self, m: Measurements, torque_total, torque_diff) -> None:
        """:meth:`update` from :class:`~controllers.measurements.Measurements` (one chair) or
        :class:`~controllers.measurements.Signals` (N chairs).

        Args:
            m: this period's measurements (NaN = missing).
            torque_total: τf applied during the period that just ended, N·m (+ forward),
                both wheels, human + motor; a float or (N,).
            torque_diff: τΔ = (τL − τR)/2 over the same period, N·m; a float or (N,).
        """
        n = self.n_chairs
        self.update(np.reshape(m.gyro_pitch_rate, (n,)), np.reshape(m.encoder, (n, 2)),
                    np.reshape(m.accel_forward, (n,)),
                    np.broadcast_to(np.asarray(torque_total, dtype=float), (n,)),
                    np.broadcast_to(np.asarray(torque_diff, dtype=float), (n,)))

    def update(self, gyro_pitch_rate: np.ndarray, encoder: np.ndarray,
               accel_forward: np.ndarray, torque_total: np.ndarray,
               torque_diff: np.ndarray) -> None:
        """Advance both filters by one period, all chairs at once.

        Mean axis z = (gyro ωp, encoder mean, a_x) with input τf; differential axis
        z = θΔ = (θenc,L − θenc,R)/2 with input τΔ. A missing channel (NaN/inf) is left out of
        its chair's update (the gain of the valid channels; :mod:`controllers.kalman`).

        Args:
            gyro_pitch_rate: ωp from the gyro, rad/s, (N,) (NaN = missing).
            encoder: (left, right) encoders, rad, relative to the frame, (N, 2) (NaN = missing).
            accel_forward: a_x, m/s², (N,) (NaN = missing).
            torque_total: τf over the period that just ended, N·m, (N,).
            torque_diff: τΔ over the same period, N·m, (N,).
        """
        tau_f, tau_diff = self._rows[:2]
        tau_f[...] = torque_total
        tau_diff[...] = torque_diff
        self._advance(gyro_pitch_rate, encoder, accel_forward)

    def update_wheels(self, gyro_pitch_rate: np.ndarray, encoder: np.ndarray,
                      accel_forward: np.ndarray, torques: np.ndarray) -> None:
        """:meth:`update` with the wheels' torques (N, 2) (left, right), N·m, over the period
        that just ended (:func:`axis_torques` gives τf and τΔ)."""
        axis_torques(torques, self._inputs[:2])
        self._advance(gyro_pitch_rate, encoder, accel_forward)

    def _advance(self, gyro_pitch_rate, encoder, accel_forward) -> None:
        """Fill the measurement rows (encoder mean and θΔ from the two encoders) and step."""
        tau_f, tau_diff, gyro, enc_mean, accel, enc_diff = self._rows
        gyro[...] = gyro_pitch_rate
        accel[...] = accel_forward
        wheels = encoder.T
        np.add(wheels[0], wheels[1], out=enc_mean)
        np.subtract(wheels[0], wheels[1], out=enc_diff)
        np.multiply(self._halves, 0.5, out=self._halves)  # mean and θΔ: (L ± R)/2
        if not self._started:
            self._initialise(gyro, accel, enc_mean, enc_diff)
            return
        if self.filter is not None:
            self.filter.advance()
            self._x = self.filter.state
            self._valid = self.filter.valid[:3]
            return
        z, z_diff = self._inputs[2:5], self._inputs[5:6]
        for i, (mean, diff) in enumerate(zip(self.mean_filter, self.diff_filter, strict=True)):
            mean.step(float(tau_f[i]), z[:, i])
            diff.step(float(tau_diff[i]), z_diff[:, i])
        self._x = np.vstack((np.array([f.x for f in self.mean_filter]).T,
                             np.array([f.x for f in self.diff_filter]).T))
        self._valid = np.array([f.valid for f in self.mean_filter]).T

    def _initialise(self, gyro: np.ndarray, accel: np.ndarray, enc_mean: np.ndarray,
                    enc_diff: np.ndarray) -> None:
        """First sample: pitch from the accelerometer (chair assumed at rest), θf from it; a
        missing channel starts its state at 0."""
        n = self.n_chairs
        x0 = np.zeros((n, 6))
        x0[:, THETA_P] = np.where(np.isfinite(accel),
                                  np.arcsin(np.clip(accel / self._g, -1.0, 1.0)), 0.0)
        x0[:, OMEGA_P] = np.where(np.isfinite(gyro), gyro, 0.0)
        x0[:, THETA_F] = np.where(np.isfinite(enc_mean),
                                  enc_mean - self._enc_pitch * x0[:, THETA_P], 0.0)
        xd0 = np.zeros((n, 3))
        xd0[:, 1] = np.where(np.isfinite(enc_diff), enc_diff, 0.0)
        if self.filter is not None:
            self.filter.initialise(np.hstack((x0, xd0)))
        else:
            for i in range(n):
                self.mean_filter[i].initialise(x0[i])
                self.diff_filter[i].initialise(xd0[i])
        self._x = np.ascontiguousarray(np.hstack((x0, xd0)).T)
        self._started = True

    # ---- estimates -----------------------------------------------------------------------
    def _out(self, a: np.ndarray):
        """(N,) per-chair values as they are shown: the array batched, a float unbatched."""
        return a if self.batched else float(a[0])

    @property
    def omega_p(self):
        """ω̂p, rad/s, + nose-up."""
        return self._out(self._x[OMEGA_P])

    @property
    def omega_f(self):
        """ω̂f, rad/s, + forward."""
        return self._out(self._x[OMEGA_F])

    @property
    def theta_p(self):
        """θ̂p, rad, + nose-up, from the horizon."""
        return self._out(self._x[THETA_P])

    @property
    def theta_f(self):
        """θ̂f, rad, + forward."""
        return self._out(self._x[THETA_F])

    @property
    def d_p(self):
        """d̂p, N·m."""
        return self._out(self._x[D_P])

    @property
    def d_f(self):
        """d̂f, N·m, + forward."""
        return self._out(self._x[D_F])

    @property
    def omega_diff(self):
        """ω̂Δ = (ω̂L − ω̂R)/2, rad/s."""
        return self._out(self._x[6])

    @property
    def theta_diff(self):
        """θ̂Δ = (θ̂L − θ̂R)/2, rad."""
        return self._out(self._x[7])

    @property
    def d_diff(self):
        """d̂Δ = (d̂L − d̂R)/2, N·m."""
        return self._out(self._x[8])

    @property
    def state(self) -> np.ndarray:
        """(ωp, ωf, θp, θf, dp, df): rad/s, rad/s, rad, rad, N·m, N·m; (6,) unbatched, (N, 6)
        batched (a copy)."""
        return self._x[:6].T.copy() if self.batched else self._x[:6, 0].copy()

    @property
    def d_wheels(self):
        """(d̂L, d̂R) = (d̂f/2 + d̂Δ, d̂f/2 − d̂Δ), N·m: a tuple of floats unbatched, (N, 2)
        batched."""
        half, dd = 0.5 * self._x[D_F], self._x[8]
        wheels = np.stack((half + dd, half - dd), axis=1)
        return wheels if self.batched else (float(wheels[0, 0]), float(wheels[0, 1]))

    @property
    def missing(self):
        """Whether (gyro, encoder, accelerometer) was missing at the last step (none before the
        first update): a tuple of bools unbatched, (N, 3) bool batched."""
        missing = ~self._valid.T
        return missing if self.batched else tuple(bool(v) for v in missing[0])
