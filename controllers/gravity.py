"""Gravity compensation by flexible disturbance attenuation (SPEC §5, Fig. 13, eq. 10-11).

Two-degree-of-freedom structure u = r + C(s)(Pn r − y), P = Pn = 1/(J s + B), C = Jd s + Bd
(+ Kd/s, optional), torques in N·m, speeds in rad/s. With Pn = P the response to r is
untouched and the disturbance sees

    y = 1/((J + Jd) s + (B + Bd)) · d          (Kd = 0, eq. 11)
    y = s/((J + Jd) s² + (B + Bd) s + Kd) · d  (Kd > 0: the chair is held on the hill)

Realisations: ``"direct"`` (default, u = C(Pn r − ω̂f) from the observer's ω̂f, θ̂f) and
``"disturbance"`` (u = −F(z)·d̂f, F = C Pn/(1 + C Pn) discretised by zero-order hold). The
direct form is clamped to ± peak per wheel with back-calculation of its nominal model
(anti-windup). Each decision, its reason and its measurements: ``docs/controllers.md``,
"gravity.py".
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from controllers.batch_math import PairwiseProduct, as_chairs, columns, per_chair
from controllers.linear_model import discretize_wheel
from wheelchair_core.errors import ConfigError, check_choice, check_range

_INF = math.inf


@dataclass(frozen=True)
class GravityParams:
    """C(s) = Jd s + Bd + Kd/s and the nominal plant.

    Attributes:
        damping_nms: Bd, N·m·s/rad. Default 40: on a 5° ramp a 100 kg chair feels
            d ≈ m g R sin γ ≈ 26 N·m; it then creeps at d/(B+Bd) ≈ 0.64 rad/s ≈ 0.2 m/s (a slow,
            controllable roll) and the motors give Bd/(B+Bd)·d ≈ 25 N·m (≈ 1/3 of 2 × 40 N·m).
        inertia_kgm2: Jd, kg·m². Default 5: about half of Jf ≈ 9.6 kg·m², so the disturbance
            response time constant (J+Jd)/(B+Bd) ≈ 0.36 s: the motor takes up a slope within
            about a second without reacting to every bump.
        stiffness_nm_rad: Kd, N·m/rad. Default 0 (off, as in the paper): the chair creeps.
        nominal_inertia_kgm2: J of Pn, kg·m²; None (default) = Jf of the chair summary.
        nominal_damping_nms: B of Pn, N·m·s/rad; None (default) = Bf of the chair summary.
        realisation: ``"direct"`` (default) or ``"disturbance"`` (see
            :class:`GravityCompensator`). The direct form's Bd, Jd, Kd, τ are checked at
            :meth:`GravityCompensator.reset` against the control period
            (:func:`check_direct_loop`: the discrete loop on Pn must stay stable with the
            gains × :data:`LOOP_GAIN_MARGIN`); e.g. Bd ≤ 268 N·m·s/rad at 50 Hz with Jd = 5,
            Jd ≤ 7.7 kg·m² at 1 kHz with Bd = 40 (Jf ≈ 9.6; the earlier rule said 0.8·Jf).
        anti_windup: clamp the compensation to ± peak motor torque per wheel and back-calculate
            the nominal model from the delivered torque (module docstring). Default True;
            False gives the unbounded law (kept to show the wind-up).
        derivative_filter_s: τ, s, of the direct form's derivative term, Jd·s/(τ s + 1)
            (a first-order roll-off, as any practical D term has). Default 0: the paper's Jd·s,
            so the disturbance response is exactly eq. 11. Its price: the observer's speed noise
            reaches the motor through Jd/dt (5000 N·m·s/rad at the defaults, 1 kHz); on a 1:12
            ramp with no push the compensation torque has a standard deviation of 3.4 N·m
            around its 24 N·m (measured, default sensors). τ = 0.01 s (a 16 Hz corner, 36 × the
            disturbance response's own (B+Bd)/(2π(J+Jd)) ≈ 0.45 Hz) brings that to 0.7 N·m
            with the same mean torque and creep speed; the response is then
            1/(J s + B + Bd + Jd s/(τ s + 1)) (:func:`disturbance_response`), the same at DC and
            ≈ 4° of phase from eq. 11 at 3 Hz. Direct form only.
    """

    damping_nms: float = 40.0
    inertia_kgm2: float = 5.0
    stiffness_nm_rad: float = 0.0
    nominal_inertia_kgm2: float | None = None
    nominal_damping_nms: float | None = None
    realisation: str = "direct"
    anti_windup: bool = True
    derivative_filter_s: float = 0.0

    def __post_init__(self) -> None:
        if not isinstance(self.anti_windup, bool):
            raise ConfigError("anti_windup", self.anti_windup, "True or False")
        check_range("damping_nms", self.damping_nms, 0.0, 1e4, "N·m·s/rad")
        check_range("inertia_kgm2", self.inertia_kgm2, 0.0, 1e3, "kg·m²")
        check_range("stiffness_nm_rad", self.stiffness_nm_rad, 0.0, 1e5, "N·m/rad")
        if self.nominal_inertia_kgm2 is not None:
            check_range("nominal_inertia_kgm2", self.nominal_inertia_kgm2, 0.0, _INF, "kg·m²",
                        low_inclusive=False)
        check_choice("realisation", self.realisation, ("direct", "disturbance"))
        check_range("derivative_filter_s", self.derivative_filter_s, 0.0, 1.0, "s")
        if self.derivative_filter_s > 0.0 and self.realisation != "direct":
            raise ConfigError("derivative_filter_s", self.derivative_filter_s,
                              "0 with realisation 'disturbance' (it filters the direct form's "
                              "Jd·s only)")
        if self.nominal_damping_nms is not None:
            check_range("nominal_damping_nms", self.nominal_damping_nms, 0.0, _INF, "N·m·s/rad")


def attenuation_filter(J: float, B: float, p: GravityParams) -> tuple[np.ndarray, np.ndarray]:
    """Numerator and denominator (descending powers of s) of F(s) = C Pn/(1 + C Pn)."""
    jd, bd, kd = p.inertia_kgm2, p.damping_nms, p.stiffness_nm_rad
    if kd > 0.0:
        num, den = np.array([jd, bd, kd]), np.array([J + jd, B + bd, kd])
    else:
        num, den = np.array([jd, bd]), np.array([J + jd, B + bd])
    # strip leading zero coefficients (Jd = 0) so that tf2ss sees a proper numerator
    while len(num) > 1 and num[0] == 0.0:
        num = num[1:]
    return num, den


def disturbance_response(J: float, B: float, p: GravityParams) -> tuple[np.ndarray, np.ndarray]:
    """Target closed loop d → ωf, 1/(Pn⁻¹ + C), descending powers of s.

    1/((J+Jd)s + B+Bd) (eq. 11), or s/((J+Jd)s² + (B+Bd)s + Kd) with Kd; with a derivative
    filter τ (C = Jd s/(τ s + 1) + Bd + Kd/s) both are multiplied through by (τ s + 1).
    """
    jd, bd, kd, tau = p.inertia_kgm2, p.damping_nms, p.stiffness_nm_rad, p.derivative_filter_s
    lag = np.array([tau, 1.0])  # τ s + 1
    # (J s + B + Bd)(τ s + 1) + Jd s: with τ = 0 this is (J + Jd) s + B + Bd
    den = np.polyadd(np.polymul([J, B + bd], lag), [jd, 0.0])
    num = lag
    if kd > 0.0:  # everything times s, plus Kd (τ s + 1)
        num = np.polymul(lag, [1.0, 0.0])
        den = np.polyadd(np.polymul(den, [1.0, 0.0]), kd * lag)
    return np.trim_zeros(num, "f"), np.trim_zeros(den, "f")


class AttenuationFilter:
    """F(z) for N chairs: the ZOH discretisation of F(s) = C Pn/(1 + C Pn), output −F·d̂.

    Per chair z ← A z + B d̂, y = C z + D d̂ (A (N, m, m), B and C (N, m), D (N,); m is the same
    for every chair, as Jd, Bd, Kd are shared); the state is kept batch-last, (m, N)
    (:mod:`controllers.batch_math`).

    Args:
        J: nominal inertia of the axis per chair, kg·m², (N,) (or a float: one chair).
        B: nominal damping of the axis per chair, N·m·s/rad, (N,) (or a float).
        params: Jd, Bd, Kd (:class:`GravityParams`; the nominal fields are ignored here).
        dt: period, s.
    """

    def __init__(self, J, B, params: GravityParams, dt: float) -> None:
        J, B = np.atleast_1d(np.asarray(J, dtype=float)), np.atleast_1d(np.asarray(B, dtype=float))
        models = []
        for j, b in zip(J.tolist(), B.tolist(), strict=True):
            num, den = attenuation_filter(j, b, params)
            if not np.any(num):  # C = 0: no compensation
                models.append((np.zeros((1, 1)), np.zeros(1), np.zeros(1), 0.0))
                continue
            from scipy.signal import cont2discrete, tf2ss  # 0.6 s of imports, at reset only

            A, Bm, C, D = tf2ss(num, den)
            Ad, Bd, Cd, Dd, _ = cont2discrete((A, Bm, C, D), dt, method="zoh")
            models.append((Ad, Bd[:, 0], Cd[0], float(Dd[0, 0])))
        A, Bv, C, D = (np.array(m) for m in zip(*models, strict=True))
        self.A, self.B, self.C, self.D = A, Bv, C, D
        self._A, self._C = columns(A), columns(C[:, None, :])  # (m, m, N), (m, 1, N)
        self._B = Bv.T.copy()  # (m, N)
        self._outputs, self._states = PairwiseProduct(self._C.shape), PairwiseProduct(self._A.shape)
        self._z = np.zeros(self._B.shape)

    def step(self, d_hat):
        """Advance with d̂ (N·m, (N,); NaN read as 0) and return the compensation −F·d̂, N·m,
        (N,)."""
        d_hat = np.where(np.isfinite(d_hat), d_hat, 0.0)
        y = self._outputs(self._C, self._z)[0] + self.D * d_hat
        self._z = self._states(self._A, self._z) + self._B * d_hat
        return -y


REALISATIONS: tuple[str, ...] = ("direct", "disturbance")

#: Half of u on each wheel: (N,) torques times this give (N, 2) (× 0.5 is exact).
_HALVES = np.array([0.5, 0.5])

#: Gain margin the direct form's discrete loop must keep, dimensionless: the loop must stay
#: stable with Bd, Jd, Kd all multiplied by it. Reason: the discrete loop gain is ≈ dt/J times
#: the controller's, so 1.25 covers a real axis inertia down to J/1.25 (a lighter rider than
#: the summary's; 1.25 is also what the earlier rule Jd < 0.8·J stood for: the backward
#: difference's root near −Jd/J). A margin on the pole radius instead would refuse every
#: setting: the plant's own slow mode sits at exp(−(B+Bd)·dt/(J+Jd)) ≈ 0.997 at 1 kHz.
LOOP_GAIN_MARGIN = 1.25


def direct_loop_poles(J: float, B: float, dt: float, bd: float, jd: float, kd: float,
                      tau: float = 0.0) -> np.ndarray:
    """Poles (z) of the direct form's discrete regulation loop on the nominal plant.

    Plant Pn = 1/(J s + B) exact at dt (:func:`~controllers.linear_model.discretize_wheel`),
    speed and angle measured exactly at each step, u[k] = −Bd ω[k] + D[k] − Kd θ[k] held over
    [t_k, t_{k+1}], D[k] = τ/(τ+dt)·D[k−1] − Jd/(τ+dt)·(ω[k] − ω[k−1]) (as implemented, so
    the past sample ω[k−1] is the loop's extra period of delay). State (ω, ω₋₁, D₋₁) and θ
    when Kd > 0 (with Kd = 0 θ does not feed back: its pole at 1 is left out).

    Args:
        J: inertia, kg·m². B: damping, N·m·s/rad. dt: period, s.
        bd: Bd, N·m·s/rad. jd: Jd, kg·m². kd: Kd, N·m/rad. tau: derivative filter τ, s.
    """
    a, c, g_w, g_th = discretize_wheel(J, B, dt)
    p, g = tau / (tau + dt), jd / (tau + dt)
    # rows: ω, ω₋₁, D₋₁, θ;   u = (−Bd − g) ω + g ω₋₁ + p D₋₁ − Kd θ
    u = np.array([-bd - g, g, p, -kd])
    M = np.array([[a, 0.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0], [-g, g, p, 0.0],
                  [c, 0.0, 0.0, 1.0]])
    M[0] += g_w * u
    M[3] += g_th * u
    n = 4 if kd > 0.0 else 3
    return np.linalg.eigvals(M[:n, :n])


def check_direct_loop(J: float, B: float, dt: float, bd: float, jd: float, kd: float,
                      tau: float = 0.0, names=("damping_nms", "inertia_kgm2",
                                               "stiffness_nm_rad")) -> None:
    """Raise ConfigError unless :func:`direct_loop_poles` with the gains times
    :data:`LOOP_GAIN_MARGIN` lie inside the unit circle (tolerance 1e-9 for the plant's own
    pole at 1 when B = Bd = 0). The error names Jd when the D term alone is unstable, else Bd
    when the loop is without Kd, else Kd (``names`` are the fields' names, in that order)."""
    m = LOOP_GAIN_MARGIN

    def radius(b, j, k):
        return float(np.max(np.abs(direct_loop_poles(J, B, dt, m * b, m * j, m * k, tau))))

    r = radius(bd, jd, kd)
    if r <= 1.0 + 1e-9:
        return
    if radius(0.0, jd, 0.0) > 1.0 + 1e-9:
        name, value = names[1], jd
    elif radius(bd, jd, 0.0) > 1.0 + 1e-9:
        name, value = names[0], bd
    else:
        name, value = names[2], kd
    raise ConfigError(name, value,
                      f"a discrete loop stable with the gains × {m} (pole radius {r:.4g} ≥ 1 "
                      f"at dt = {dt:g} s, J = {J:.4g} kg·m²): lower it or the period")


class GravityCompensator:
    """Gravity compensation, motor torque added to the assistance (module docstring), N chairs.

    Two realisations of the same 2-DOF law (``GravityParams.realisation``):

    * ``"direct"`` (default): u = C (Pn r − ω̂f) = Bd e + Jd ė + Kd ∫e, e = ωn − ω̂f, with ωn
      (and θn) the nominal model Pn driven by the reference r (the push applied over the last
      period + the last assistance), ė by a backward difference at the period (rolled off
      as Jd s/(τ s + 1) when ``derivative_filter_s`` = τ > 0), ∫e = θn − θ̂f.
    * ``"disturbance"``: u = −F(z) d̂f from the observer's disturbance estimate.

    Both give eq. 11 when the chair behaves like Pn. They differ in the real chair: the
    disturbance form leaves the plant's own damping B (≈ 1 N·m·s/rad) in charge of the creep
    speed, so a 0.3 N·m bias of d̂f moves the creep by 0.3/B ≈ 0.3 rad/s (in the env on a 5°
    ramp it crept several times faster than d/(B+Bd)). The direct form feeds back the
    measured speed itself and creeps at d/(B_true + Bd) whatever small bias the observer has.

    Args:
        params: :class:`GravityParams`.

    Attributes:
        nominal: (J, B) of Pn per chair, kg·m² and N·m·s/rad, each (N,).
    """

    name = "gravity"

    def __init__(self, params: GravityParams | None = None) -> None:
        self.params = params if params is not None else GravityParams()
        self._filter: AttenuationFilter | None = None
        self._direct = self.params.realisation == "direct"
        self._start(np.full(1, math.inf), (1.0, 0.0, 0.0, 0.0), 1e-3)
        self.nominal = (np.full(1, math.nan), np.full(1, math.nan))

    def _start(self, peak: np.ndarray, pn, dt: float) -> None:
        """The state at rest for chairs of motor limit ``peak`` (N·m, (N,)) and Pn ``pn``."""
        p = self.params
        n = len(peak)
        zeros = np.zeros(n)
        # Pn discretised per chair: (a, c, gω, gθ) of linear_model.discretize_wheel
        self._pn = tuple(np.broadcast_to(np.asarray(v, dtype=float), (n,)) for v in pn)
        self._wn, self._thn = zeros, zeros  # the nominal state (ωn, θn), rad/s, rad
        self._r_prev = zeros  # the last assistance as the motors can give it, N·m
        self._e_prev = self._e_before = zeros  # e at the last step and the one before, rad/s
        self._d_term = self._d_before = zeros  # the Jd·s term at those steps, N·m
        self._w_hat = self._k_term = zeros  # ω̂f and the Kd term of the last step
        self._u = zeros  # the last u returned (clamped), N·m (both wheels)
        self._started = False
        # Jd·s/(τ s + 1) by a backward difference: D = τ/(τ+dt)·D₋₁ + Jd/(τ+dt)·(e − e₋₁);
        # τ = 0 is the plain backward difference Jd (e − e₋₁)/dt, to the bit
        tau = p.derivative_filter_s
        self._d_pole = tau / (tau + dt)
        self._d_span = tau + dt
        self._d_gain = p.inertia_kgm2 / (tau + dt)
        self._peak = peak if p.anti_windup else np.full(n, math.inf)  # per wheel, N·m
        self._wheel_limits = (-self._peak[:, None], self._peak[:, None])  # (N, 1) each
        self._limit = 2.0 * self._peak  # |u|, both wheels, N·m

    def reset(self, chair, dt: float) -> None:
        """Discretise Pn (and F) per chair at period dt (s); nominal J, B default to each
        chair's Jf, Bf.

        Raises:
            ConfigError: naming ``damping_nms``, ``inertia_kgm2`` or ``stiffness_nm_rad`` when
                the direct form's discrete loop (:func:`check_direct_loop`) cannot carry them
                for some chair at dt.
        """
        p = self.params
        chairs, _ = as_chairs(chair)
        J = per_chair(chairs, "wheel_axis_inertia_kgm2") if p.nominal_inertia_kgm2 is None \
            else np.full(len(chairs), p.nominal_inertia_kgm2)
        B = per_chair(chairs, "wheel_axis_damping_nms") if p.nominal_damping_nms is None \
            else np.full(len(chairs), p.nominal_damping_nms)
        self.nominal = (J, B)
        if self._direct:  # the discrete loop, with a gain margin
            for j, b in zip(J.tolist(), B.tolist(), strict=True):
                check_direct_loop(j, b, dt, p.damping_nms, p.inertia_kgm2, p.stiffness_nm_rad,
                                  p.derivative_filter_s)
        self._filter = AttenuationFilter(J, B, p, dt)
        pn = np.array([discretize_wheel(j, b, dt)
                       for j, b in zip(J.tolist(), B.tolist(), strict=True)]).T
        self._start(per_chair(chairs, "peak_motor_torque_nm"), pn, dt)

    def total(self, d_hat):
        """Disturbance form: advance F with d̂f (N·m, (N,)), return −F·d̂f, N·m (+ forward)."""
        return self._filter.step(np.broadcast_to(np.asarray(d_hat, dtype=float),
                                                 self._u.shape))

    def _back_calculate(self, u_applied: np.ndarray, where: np.ndarray) -> None:
        """Reset ωn so that the direct law gives ``u_applied`` (N·m) at the last step, for the
        chairs in ``where`` (bool (N,)) whose ω̂f is finite."""
        g = self._d_gain
        gain = self.params.damping_nms + g
        if gain <= 0.0:
            return
        where = where & np.isfinite(self._w_hat)
        # u = Bd e + D + K with D = pole·D₋₁ + g (e − e₋₁): solved for e
        d_rest = self._d_pole * self._d_before - g * self._e_before
        e = (u_applied - self._k_term - d_rest) / gain
        self._e_prev = np.where(where, e, self._e_prev)
        self._d_term = np.where(where, d_rest + g * e, self._d_term)
        self._wn = np.where(where, self._w_hat + e, self._wn)

    def applied(self, left: np.ndarray, right: np.ndarray) -> None:
        """What the motors delivered of the last :meth:`torque` (N·m per wheel, (N,) each):
        where it is less than the law's, the nominal model is back-calculated (module
        docstring, anti-windup). A chair given exactly its torque is left as it is."""
        if not (self._direct and self.params.anti_windup):
            return
        u_applied = left + right
        cut = u_applied != self._u
        if np.logical_or.reduce(cut):
            self._back_calculate(u_applied, cut)
            self._u = np.where(cut, u_applied, self._u)

    def torque(self, estimate, push: np.ndarray, assist: np.ndarray) -> np.ndarray:
        """Per-wheel compensation (N, 2) (left, right), N·m.

        Args:
            estimate: the observer (ω̂f, θ̂f, d̂f; floats or (N,)).
            push: rider's torques applied over the period that just ended, N·m, (N, 2).
            assist: this step's assistance, N·m (applied over the coming period), (N, 2).
        """
        p = self.params
        lim = self._limit
        if not self._direct:
            u = np.minimum(np.maximum(self.total(estimate.d_f), -lim), lim)
            self._u = u
            return u[:, None] * _HALVES
        # direct form: u = C (Pn r − ω̂f) = Bd e + Jd ė + Kd ∫e, e = ωn − ω̂f
        omega_hat = estimate.omega_f
        kd = p.stiffness_nm_rad
        # r over the period that just ended: that push + last step's assist as the motors gave it
        r = push[:, 0] + push[:, 1] + self._r_prev
        low, high = self._wheel_limits
        given = np.minimum(np.maximum(assist, low), high)
        self._r_prev = given[:, 0] + given[:, 1]
        if not self._started:
            n = len(self._u)
            self._wn = np.broadcast_to(np.asarray(omega_hat, dtype=float), (n,)).copy()
            self._thn = np.broadcast_to(np.asarray(estimate.theta_f, dtype=float), (n,)).copy()
            self._started = True
        else:
            # xn = F xn + G r  (Pn driven by the reference; linear_model.discretize_wheel);
            # θn enters only the Kd term, so it is advanced only with Kd > 0
            a, c, g_w, g_th = self._pn
            wn = self._wn
            self._wn = a * wn + g_w * r
            if kd > 0.0:
                self._thn = self._thn + c * wn + g_th * r
        e = self._wn - omega_hat
        self._e_before, self._d_before = self._e_prev, self._d_term
        self._d_term = p.inertia_kgm2 * ((e - self._e_before) / self._d_span)
        if self._d_pole:  # τ > 0: D = τ/(τ+dt)·D₋₁ + Jd/(τ+dt)·(e − e₋₁)
            self._d_term = self._d_pole * self._d_before + self._d_term
        self._e_prev = e
        self._w_hat = omega_hat
        u = p.damping_nms * e + self._d_term
        if kd > 0.0:
            self._k_term = kd * (self._thn - estimate.theta_f)
            u = u + self._k_term
        if not np.logical_and.reduce(np.abs(u) <= lim):  # NaN/inf or beyond the clamp
            finite = np.isfinite(u)
            if not np.logical_and.reduce(finite):
                # NaN/inf estimate: no compensation, and none carried on in D
                self._d_term = np.where(finite | np.isfinite(self._d_term), self._d_term, 0.0)
                u = np.where(finite, u, 0.0)
            over = np.abs(u) > lim  # beyond the clamp: clamp and back-calculate
            if np.logical_or.reduce(over):
                u = np.where(over, np.copysign(lim, u), u)
                self._back_calculate(u, over)
        self._u = u
        return u[:, None] * _HALVES  # split equally between the wheels
