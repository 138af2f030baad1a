"""Power assistance, eq. 8, with the assistance-ratio laws (SPEC §4).

Per wheel: T_assist = α · L(s) · T_human, N·m, with L(s) = 1/(1 + τ s), τ =
``rise_time_constant_s`` while the lagged push grows in magnitude and ``fall_time_constant_s``
while it fades; discretised exactly for a push held over each period,
y[k] = a·y[k−1] + (1 − a)·x[k], a = exp(−dt/τ). α multiplies the lag's output; while a lag
fades its assist never grows (``LagParams.monotone_fade``); an assisted-speed limit
(:class:`AssistSpeedLimit`) tapers the assist that drives along the motion above 1.2 m/s to 0
at 1.67 m/s. Each decision, its reason and its measurements:
``docs/controllers.md``, "assistance.py".
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from controllers import phase_plane
from controllers.batch_math import as_chairs, per_chair
from wheelchair_core.errors import ConfigError, check_range

_INF = math.inf


@dataclass(frozen=True)
class LagParams:
    """Eq. 8's first-order lag.

    Attributes:
        rise_time_constant_s: τ while the push grows, s. Default 0.08 s (paper, Fig. 6).
        fall_time_constant_s: τ while it fades, s. Default 1.0 s (paper, Fig. 6).
        switch_deadband_nm: a push of magnitude at most this, N·m, never selects the rise time
            constant (it only fades the lag). Default 1.0 N·m = 5 σ of the env's push-rim
            noise (``SensorConfig.pushrim_noise_std_nm`` = 0.2 N·m), crossed by noise about
            once in 3·10⁶ samples. Without it, each noise sample of sign opposite to a fading
            lag reads as "an opposite push" and takes a rise-τ step, so the fade runs at
            ≈ 2·τrise instead of τfall and the two wheels' fades differ by several N·m of
            assist, which steers the chair. 1 N·m is far below any deliberate push
            (10-25 N·m peaks), so a real push still rises at once.
        monotone_fade: whether the assist of a wheel may only shrink in magnitude while its lag
            fades (module docstring). Default True.
    """

    rise_time_constant_s: float = 0.08
    fall_time_constant_s: float = 1.0
    switch_deadband_nm: float = 1.0
    monotone_fade: bool = True

    def __post_init__(self) -> None:
        check_range("rise_time_constant_s", self.rise_time_constant_s, 0.0, _INF, "s",
                    low_inclusive=False)
        check_range("fall_time_constant_s", self.fall_time_constant_s, 0.0, _INF, "s",
                    low_inclusive=False)
        check_range("switch_deadband_nm", self.switch_deadband_nm, 0.0, _INF, "N·m")
        if not isinstance(self.monotone_fade, bool):
            raise ConfigError("monotone_fade", self.monotone_fade, "True or False")


class SwitchedLag:
    """Eq. 8's lag with the rise/fall switch, exact at the period, on any shape of pushes
    ((N, 2): N chairs, left and right; a scalar: one wheel).

    y[k] = a·y[k−1] + (1 − a)·x[k], a = exp(−dt/τ), τ = τrise on a rising step, else τfall.

    Args:
        params: :class:`LagParams`.
        dt: control period, s.

    Attributes:
        y: the lagged push, N·m (0 before the first step).
        rising: whether the last step used the rise time constant (same shape as y).
    """

    def __init__(self, params: LagParams, dt: float) -> None:
        self.params = params
        self._deadband = params.switch_deadband_nm
        self._a_rise = math.exp(-dt / params.rise_time_constant_s)
        self._a_fall = math.exp(-dt / params.fall_time_constant_s)
        self._c_rise, self._c_fall = 1.0 - self._a_rise, 1.0 - self._a_fall  # 1 − a
        self.reset()

    def reset(self) -> None:
        """Back to rest (y = 0)."""
        self.y = np.float64(0.0)
        self.rising = np.False_

    def step(self, x):
        """Advance with the push x (N·m) and return the lagged push (N·m, x's shape).

        Rising where x·(x − y) > 0 and |x| > ``switch_deadband_nm``: the output moves toward x
        in x's direction (growing in magnitude, or crossing zero toward an opposite push);
        a push inside the deadband (sensor noise about zero) only lets the lag fade.
        """
        x = np.asarray(x, dtype=float)
        toward = x - self.y
        rising = self.rising = (np.abs(x) > self._deadband) & (x * toward > 0.0)
        # y[k] = a·y[k−1] + (1 − a)·x[k], written y[k−1] + (1 − a)·(x[k] − y[k−1])
        self.y = self.y + np.where(rising, self._c_rise, self._c_fall) * toward
        return self.y


@dataclass(frozen=True)
class AssistSpeedLimit:
    """Assisted-speed limit: the ratio tapers linearly to 0 between two speeds (module docstring).

    g(v) = 1 for |v| ≤ v₁, (v₂ − |v|)/(v₂ − v₁) for v₁ < |v| < v₂, 0 for |v| ≥ v₂ (and for an
    unknown, NaN, speed: no assistance on an unknown speed is the safe choice).

    Attributes:
        full_assist_below_m_s: v₁, m/s. Default 1.2 m/s (4.3 km/h): full assistance up to a
            brisk walking pace, so everyday propulsion (0.9-1.4 m/s) is assisted almost fully.
        no_assist_above_m_s: v₂, m/s (> v₁). Default 1.67 m/s = 6 km/h: the legal speed of a
            wheelchair in Japan (JIS T 9208, Road Traffic Act) and the EN 12184 class A/B
            assistance cut-off.
    """

    full_assist_below_m_s: float = 1.2
    no_assist_above_m_s: float = 1.67

    def __post_init__(self) -> None:
        check_range("full_assist_below_m_s", self.full_assist_below_m_s, 0.0, 10.0, "m/s")
        check_range("no_assist_above_m_s", self.no_assist_above_m_s,
                    self.full_assist_below_m_s, 10.0, "m/s", low_inclusive=False)

    def factor(self, speed_m_s):
        """g(v) ∈ [0, 1], dimensionless, for forward speeds v (m/s, either sign; scalar or
        array: the same shape back, a numpy scalar for a scalar)."""
        lo, hi = self.full_assist_below_m_s, self.no_assist_above_m_s
        taper = (hi - np.abs(speed_m_s)) / (hi - lo)  # ≥ 1 at or below v₁, ≤ 0 from v₂
        return np.fmin(np.fmax(taper, 0.0), 1.0)[()]  # fmax: NaN (unknown speed) → 0


class RatioLaw(Protocol):
    """An assistance-ratio law: α per chair from the observer's estimate (or None)."""

    def reset(self, chair) -> None:
        """Take θtip, k, … from a ChairSummary or a sequence of them."""

    def ratio(self, estimate):
        """α, dimensionless, ≥ 0: (N,) or a scalar for every chair."""

    @property
    def max_ratio(self) -> float:
        """The largest α the law can give, dimensionless (for the safety factor α/α_max of a
        law without its own ``safety``)."""


@dataclass(frozen=True)
class ConstantRatio:
    """The conventional unit: a fixed α that ignores slope and pitch.

    Attributes:
        alpha: assistance ratio, dimensionless. Default 3.0: the largest ratio in the paper's
            plots, and the same as :attr:`PhasePlaneRatioParams.alpha_max`, so the two differ
            only in the law.
    """

    alpha: float = 3.0

    def __post_init__(self) -> None:
        check_range("alpha", self.alpha, 0.0, 10.0)

    @property
    def max_ratio(self) -> float:
        """The largest α this law gives (the constant itself)."""
        return self.alpha

    def reset(self, chair) -> None:
        """Nothing to take from the chair."""

    def ratio(self, estimate) -> float:
        """α (the same constant for every chair)."""
        return self.alpha


@dataclass(frozen=True)
class PhasePlaneRatioParams:
    """Eq. 9 tuning.

    Attributes:
        alpha_max: largest assistance ratio, dimensionless. Default 3.0: the paper does not state
            it; its plots show ratios up to about 3 (SPEC §4).
        beta: β, s. Default 3.0 s: the paper's safe value (0.5 s is too weak).
    """

    alpha_max: float = 3.0
    beta: float = 3.0

    def __post_init__(self) -> None:
        check_range("alpha_max", self.alpha_max, 0.0, 10.0)
        check_range("beta", self.beta, 0.0, 100.0, "s")


class PhasePlaneRatio:
    """Eq. 9: α = α_max·exp(β ω̂p/φ̂), φ̂ = θ̂p − θtip, θtip per chair from the summaries.

    Eq. 9 is :func:`controllers.phase_plane.alpha_law`, looked up on that module at every
    :meth:`ratio` (so a replacement there takes effect at the next step).

    Attributes:
        theta_tip: θtip of each chair, rad, (N,).
        safety: eq. 9's normalised value s = exp(β ω̂p/φ̂) ∈ [0, 1] of the last :meth:`ratio`,
            (N,) (1 moving away from the balance point, 0 at or past it or without an
            estimate), so α = α_max·s. It does not depend on α_max: with α_max = 0 (no
            assistance) the anti-tip gate on the compensators still closes in region C.
    """

    def __init__(self, params: PhasePlaneRatioParams | None = None) -> None:
        self.params = params if params is not None else PhasePlaneRatioParams()
        self.theta_tip = np.full(1, math.nan)
        self.safety = np.zeros(1)

    @property
    def max_ratio(self) -> float:
        """α_max."""
        return self.params.alpha_max

    def reset(self, chair) -> None:
        """θtip from the chair summaries, rad."""
        chairs, _ = as_chairs(chair)
        self.theta_tip = per_chair(chairs, "theta_tip_rad")
        self.safety = np.zeros(len(chairs))

    def ratio(self, estimate) -> np.ndarray:
        """α per chair from the observer's θ̂p, ω̂p (0 when there is no estimate: safe)."""
        if estimate is None:
            self.safety = np.zeros_like(self.theta_tip)
            return self.safety
        # α = α_max·s with s = alpha_law(…, 1, …): α_max·exp(x) either way, to the bit
        phi = phase_plane.balance_offset(estimate.theta_p, self.theta_tip)
        self.safety = phase_plane.alpha_law(phi, estimate.omega_p, 1.0, self.params.beta)
        return self.params.alpha_max * self.safety


class PowerAssist:
    """Eq. 8 per wheel with a ratio law: T_assist,i = α · L(s) T_human,i, for N chairs.

    With a speed limit, a wheel's assist that drives along the motion (T·v > 0) is multiplied by
    g(v) (:class:`AssistSpeedLimit`) before the monotone fade, so assist cut by the limit is
    not delivered later in the same fade either.

    Args:
        law: the ratio law (:class:`ConstantRatio`, :class:`PhasePlaneRatio`, …).
        lag: :class:`LagParams`.
        speed_limit: :class:`AssistSpeedLimit`, or None (default) for eq. 8 alone (the
            factory's named units all have one).

    Attributes (of the last :meth:`torque`, each (N,)):
        alpha: α of the ratio law, dimensionless.
        safety: s ∈ [0, 1]: the law's own ``safety`` when it has one (eq. 9's normalised
            value, :attr:`PhasePlaneRatio.safety`: 1 in normal stance, → 0 as the chair heads
            for the balance point, 0 at or past it, whatever α_max, even 0); for a law
            without one α/α_max with α_max its ``max_ratio`` read at :meth:`reset` (1 when
            that is 0; a constant ratio, which ignores pitch, always 1).
        speed_factor: g(v) of the speed limit (1 without one).
        limiting: whether g(v) < 1 for some chair (a bool; False without a limit).
    """

    def __init__(self, law: RatioLaw, lag: LagParams | None = None,
                 speed_limit: AssistSpeedLimit | None = None) -> None:
        self.law = law
        self.lag_params = lag if lag is not None else LagParams()
        self.speed_limit = speed_limit
        self.lag = SwitchedLag(self.lag_params, 1.0)
        self._has_safety = hasattr(law, "safety")
        self._top = law.max_ratio
        self._ones = np.ones(1)
        self._reset_state()

    def _reset_state(self) -> None:
        n = len(self._ones)
        self.lag.reset()
        self._last = np.zeros((n, 2))  # the last assist torques, N·m
        self._ratio = np.zeros(n)  # the law's last α: (N,) or one float for every chair
        self._safety = np.full(n, 0.0 if self._has_safety or self._top > 0.0 else 1.0)
        self.speed_factor = np.ones(n)
        self.limiting = False

    @property
    def alpha(self) -> np.ndarray:
        """α of the last :meth:`torque`, (N,)."""
        return self._ones * self._ratio

    @property
    def safety(self) -> np.ndarray:
        """s of the last :meth:`torque`, (N,) (see the class docstring)."""
        if self._has_safety:
            return self.law.safety
        if self._top > 0.0:
            return self.alpha / self._top
        return self._safety

    def reset(self, chair, dt: float) -> None:
        """Rebuild the lags at period dt (s) and reset the law for ``chair`` (one or N)."""
        chairs, _ = as_chairs(chair)
        self._ones = np.ones(len(chairs))
        self.lag = SwitchedLag(self.lag_params, dt)
        self.law.reset(chair)
        self._top = self.law.max_ratio
        self._reset_state()

    def torque(self, push: np.ndarray, estimate, speed_m_s=math.nan) -> np.ndarray:
        """Assist torques (N, 2) (left, right), N·m, + forward.

        Args:
            push: the measured hand-rim torques (N, 2) (left, right), N·m, + forward.
            estimate: the observer, or None (for the ratio law).
            speed_m_s: the unit's forward speed, m/s, + forward, (N,) (used only with a speed
                limit; NaN, the default, then gives no assistance along either direction).
        """
        lagged = self.lag.step(push)
        alpha = self._ratio = self.law.ratio(estimate)
        torque = (alpha[:, None] if isinstance(alpha, np.ndarray) else alpha) * lagged
        if self.speed_limit is not None:
            speed = speed_m_s if isinstance(speed_m_s, np.ndarray) else self._ones * speed_m_s
            g = self.speed_factor = self.speed_limit.factor(speed)
            self.limiting = bool(np.logical_or.reduce(g < 1.0))
            if self.limiting:  # else g = 1 for every chair: nothing to taper
                # along the motion (or unknown speed): tapered; against it (braking): kept
                torque = np.where(torque * speed[:, None] < 0.0, torque, torque * g[:, None])
        if self.lag_params.monotone_fade:  # while fading, |T| never grows (module docstring)
            grows = np.abs(torque) > np.abs(self._last)
            # grows > rising: grows and not rising (booleans)
            torque = np.where(grows > self.lag.rising, np.copysign(self._last, torque), torque)
        self._last = torque
        return torque
