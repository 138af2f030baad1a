"""Lateral (cross-slope) compensation (SPEC §6; proposed in the paper's IV-F, never validated).

On a cross slope, lateral gravity on the body (CoM ahead of the rear axle) yaws the chair
downhill: one wheel is driven forward relative to the other, i.e. a differential disturbance
dΔ = (dL − dR)/2 on the half-difference axis of the wheels. The compensator answers with a
differential torque τΔ (τ_L += τΔ, τ_R −= τΔ): more forward torque on the downhill wheel.

**[decision] realisation.** The two-degree-of-freedom structure of SPEC §5 on the differential
axis, nominal model PnΔ = 1/((Jf/2) s + Bf/2) (each wheel carries half of Jf, Bf), controller
CΔ = BdΔ + KdΔ/s on the wheel-speed difference, written in the *direct* form of Fig. 13:

    τΔ = CΔ (PnΔ rΔ − ω̂Δ) = KdΔ (θnΔ − θ̂Δ) + BdΔ (ωnΔ − ω̂Δ),

where (θnΔ, ωnΔ) is PnΔ driven by the rider's and the assistance's differential torque rΔ (so the
rider still steers) and (θ̂Δ, ω̂Δ) come from the differential observer (θΔ is read exactly from
the two encoders: frame pitch cancels). For a chair that behaves like PnΔ this *is* the feedback
of the disturbance difference −FΔ d̂Δ (FΔ = CΔPnΔ/(1 + CΔPnΔ)), and the disturbance difference
meets s/((Jf/2) s² + (Bf/2 + BdΔ) s + KdΔ): a steady dΔ leaves a bounded heading offset
dΔ/KdΔ instead of a growing drift.

Why not the disturbance-estimate form −FΔ·d̂Δ (as the gravity compensator does): the ground ties
the wheels together in yaw (tyre and caster scrub), so a differential torque produces far less
differential motion than PnΔ predicts; d̂Δ then reads the compensator's own torque back, the loop
gain at DC is FΔ(0) = BdΔ/(Bf/2 + BdΔ) ≈ 1, and in the env the torque wandered to several N·m on
*flat* ground and made the heading drift worse. The direct form feeds back measured motion
through the real plant (passive), so it stays stable whatever the scrub.

**[decision] saturation and steering.** The same scrub makes PnΔ run ahead of the chair whenever
the rider steers, and the law then *enforces* PnΔ's heading: after a steering push the
heading keeps turning, the differential torque pinned at the motor limit. Three measures:

* τΔ is clamped to ± ``peak_motor_torque_nm`` (what one motor can give, since τΔ is added to one
  wheel and taken from the other);
* back-calculation: when less than the law's τΔ is delivered (this clamp, or the motor room
  the assistance leaves, reported by :class:`~controllers.composed.PaperController` through
  :meth:`LateralCompensator.applied`), the nominal state's distance from the estimate is scaled
  by the delivered share λ, (θnΔ, ωnΔ) ← (θ̂Δ, ω̂Δ) + λ·(θnΔ − θ̂Δ, ωnΔ − ω̂Δ), so the law
  (linear in that distance) gives exactly what was delivered and |τΔ| never winds up. The
  speed limit's cut of one wheel's forward part is *not* reported: it is a persistent partial
  cut at cruising speed, and a nominal model that tracked it collapses onto the estimate and
  loses the stiffness (on a 5° cross slope the drift is then that of the bare chair);
* the reference drives PnΔ only while the *rider* steers (|push half-difference| above
  ``reference_deadband_nm``): eq. 8's fading assist (τ_fall = 1 s) keeps the rider's last
  steering in memory for seconds after the hand left the rim, and PnΔ, driven by it, went on
  turning by ≈ 2 rad of wheel difference that the scrubbing chair, left alone, does not (7.5°).
  While the rider does not steer, PnΔ only coasts to rest (its own (Bf/2 + 20)/(Jf/2) ≈ 4.3 /s)
  and the compensator holds the heading against the fading assist's differential as it does
  against the cross slope's (what is left: the coast of PnΔ and the ≤ peak/KdΔ = 0.04 rad the
  back-calculation leaves it ahead). Re-anchoring PnΔ on the estimate when the steering ends is
  worse: single rim-noise samples above the deadband (3.5 σ) then count as "steering" every few
  seconds and each re-anchoring drops the held offset.

All of it works on a batch of N chairs, (N,) per chair, the branches masks
(:mod:`controllers.batch_math`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from controllers.batch_math import as_chairs, per_chair
from controllers.gravity import check_direct_loop
from controllers.linear_model import discretize_wheel
from wheelchair_core.errors import ConfigError, check_range


@dataclass(frozen=True)
class LateralParams:
    """CΔ = BdΔ + KdΔ/s on the half-difference of the wheel speeds.

    Attributes:
        stiffness_nm_rad: KdΔ, N·m/rad. Default 1000. A 5° cross slope yaws an adult chair with
            m g sin γ · x_com ≈ 11 N·m; on the one-point caster model the estimated
            differential disturbance the compensator has to answer is 1.3-5 N·m (measured
            d̂Δ, paper controller, default strokes). The heading offset it leaves,
            2R/W·dΔ/KdΔ, must stay small against the drift it replaces: at the former 100 it
            was 2R/W·1.3/100 ≈ 0.014 rad and the drift at 10 m fell only from 0.027 to 0.021
            rad (−24 %); at 1000 it is 0.013 rad against 0.027 (−53 %), and with α_max = 0.5
            (rider-like speed) 0.013 against 0.042. Upper bound: one encoder count of θΔ
            (π/1024 rad) is then 3 N·m of differential torque, still below the 0.5 mrad
            flat-ground heading test (``test_controllers_closed_loop``).
        damping_nms: BdΔ, N·m·s/rad. Default 60: keeps a damping ratio near 0.5 with the
            stiffer KdΔ, 60/(2·√(1000·J)) ≈ 0.4-0.5 for the chair's differential inertia
            J ≈ 3-5 kg·m² (wheels plus yaw).
        nominal_damping_nms: extra damping of the nominal differential model PnΔ, N·m·s/rad,
            added to Bf/2. Default 20: the ground resists yaw (scrub) far more than Bf/2, and a
            nominal model without it turns the noise of the measured differential push
            (α × 0.2 N·m, correlated over the 1 s fall lag) into a reference heading that
            drifts by tenths of a rad in seconds, which the compensator then *enforces*. With it
            a steady differential push r steers at rΔ/(Bf/2 + 20) rad/s of wheel difference.
        reference_deadband_nm: soft threshold on the differential reference rΔ (push + assist
            half-difference), N·m: rΔ − sign(rΔ)·db outside ±db, 0 inside. Default 0.5 N·m
            = 2.5 × the env's rim noise σ (``SensorConfig.pushrim_noise_std_nm`` = 0.2 N·m),
            i.e. 3.5 σ of rΔ, whose noise is the half-difference of two rim noises,
            σ/√2 = 0.14 N·m (measured 0.14 on flat ground with a symmetric push). Without it
            the nominal model integrates that noise into a heading the compensator then
            enforces (flat ground, 8 s: 0.7-1.8 mrad of drift against 0.05-0.12 mrad without
            the compensator). A deliberate steering push is several N·m of rΔ, so steering is
            kept (its reference is reduced by db).
    """

    stiffness_nm_rad: float = 1000.0
    damping_nms: float = 60.0
    nominal_damping_nms: float = 20.0
    reference_deadband_nm: float = 0.5

    def __post_init__(self) -> None:
        check_range("stiffness_nm_rad", self.stiffness_nm_rad, 0.0, 1e4, "N·m/rad")
        check_range("damping_nms", self.damping_nms, 0.0, 1e4, "N·m·s/rad")
        check_range("nominal_damping_nms", self.nominal_damping_nms, 0.0, 1e4, "N·m·s/rad")
        check_range("reference_deadband_nm", self.reference_deadband_nm, 0.0, 100.0, "N·m")


#: τΔ on the left wheel, −τΔ on the right: (N,) τΔ times this give (N, 2) (× ±1 is exact).
_DIFFERENTIAL = np.array([1.0, -1.0])


class LateralCompensator:
    """Differential torque from the differential-axis estimates (module docstring), N chairs.

    Args:
        params: :class:`LateralParams`.
        anti_windup: the clamp, the back-calculation and the steering-only reference (module
            docstring, "saturation and steering"). Default True; False gives the unbounded
            law (kept to show the wind-up; the factory's ``anti_windup`` sets both
            compensators).
    """

    name = "lateral"
    #: told only of the motor room, not of the speed limit's cut (module docstring)
    reports_speed_limit = False

    def __init__(self, params: LateralParams | None = None, anti_windup: bool = True) -> None:
        if not isinstance(anti_windup, bool):
            raise ConfigError("anti_windup", anti_windup, "True or False")
        self.params = params if params is not None else LateralParams()
        self.anti_windup = anti_windup
        self._start(np.full(1, math.inf), (1.0, 0.0, 0.0, 0.0))

    def _start(self, peak: np.ndarray, pn) -> None:
        """The state at rest for chairs of motor limit ``peak`` (N·m, (N,)) and PnΔ ``pn``."""
        n = len(peak)
        zeros = np.zeros(n)
        # PnΔ discretised per chair: (a, c, gω, gθ) of linear_model.discretize_wheel
        self._pn = tuple(np.broadcast_to(np.asarray(v, dtype=float), (n,)) for v in pn)
        self._wn, self._thn = zeros, zeros  # the nominal state (ωnΔ, θnΔ), rad/s, rad
        self._zeros = zeros  # a zero reference, N·m (never written into)
        self._assist_prev = np.zeros((n, 2))  # the last assistance (left, right), N·m
        self._started = False
        self._peak = peak if self.anti_windup else np.full(n, math.inf)  # |τΔ| limit, N·m
        self._u = zeros  # the last τΔ returned, N·m
        self._w_hat = self._th_hat = zeros  # the estimates it was computed from

    def reset(self, chair, dt: float) -> None:
        """Discretise PnΔ (ωnΔ, θnΔ) per chair at period dt (s): Jf/2 and Bf/2 +
        nominal_damping_nms.

        Raises:
            ConfigError: naming ``damping_nms`` or ``stiffness_nm_rad`` when the discrete loop
                (:func:`~controllers.gravity.check_direct_loop`) cannot carry them at dt.
        """
        p = self.params
        chairs, _ = as_chairs(chair)
        pn = []
        for c in chairs:
            j = c.wheel_axis_inertia_kgm2 / 2.0
            # the discrete loop τΔ = −KdΔ θΔ − BdΔ ωΔ on Jf/2, Bf/2 (the least damped axis
            # the chair can be, scrub left out), with the gravity compensator's gain margin
            check_direct_loop(j, c.wheel_axis_damping_nms / 2.0, dt, p.damping_nms, 0.0,
                              p.stiffness_nm_rad)
            pn.append(discretize_wheel(j, c.wheel_axis_damping_nms / 2.0
                                       + p.nominal_damping_nms, dt))
        self._start(per_chair(chairs, "peak_motor_torque_nm"), np.array(pn).T)

    def applied(self, left: np.ndarray, right: np.ndarray) -> None:
        """What the motors delivered of the last :meth:`torque` (N·m per wheel, (N,) each).

        The delivered differential τΔ = (left − right)/2 is a share λ ∈ [0, 1] of the law's
        τΔ; where λ < 1 the nominal state's distance from the estimate is scaled by λ,
        (θnΔ, ωnΔ) ← (θ̂Δ, ω̂Δ) + λ (θnΔ − θ̂Δ, ωnΔ − ω̂Δ), so that the law (linear in that
        distance) gives exactly the delivered torque (back-calculation, module docstring).
        """
        if not self.anti_windup:
            return
        u = self._u
        active = u != 0.0
        share = np.divide(0.5 * (left - right), u, out=np.ones(u.shape), where=active)
        cut = active & (share < 1.0)
        if np.logical_or.reduce(cut):
            share = np.maximum(share, 0.0)
            self._rescale(share, cut)
            self._u = np.where(cut, share * u, u)

    def _rescale(self, share: np.ndarray, where: np.ndarray) -> None:
        """(θnΔ, ωnΔ) ← (θ̂Δ, ω̂Δ) + share·(θnΔ − θ̂Δ, ωnΔ − ω̂Δ) for the chairs in ``where``."""
        self._wn = np.where(where, self._w_hat + share * (self._wn - self._w_hat), self._wn)
        self._thn = np.where(where, self._th_hat + share * (self._thn - self._th_hat),
                             self._thn)

    def torque(self, estimate, push: np.ndarray, assist: np.ndarray) -> np.ndarray:
        """(N, 2) (left, right) torques, N·m, + forward: (τΔ, −τΔ).

        Args:
            estimate: the observer (``omega_diff``, ``theta_diff``; floats or (N,)).
            push: rider's torques applied over the period that just ended, N·m, (N, 2).
            assist: this step's assistance torques, N·m (applied over the coming period),
                (N, 2).
        """
        p = self.params
        w_hat, th_hat = estimate.omega_diff, estimate.theta_diff
        db = p.reference_deadband_nm
        if not self._started:  # align the nominal model with the chair's first reading
            n = len(self._peak)
            self._wn = np.zeros(n)
            self._thn = np.broadcast_to(np.asarray(th_hat, dtype=float), (n,)).copy()
            self._started = True
        else:
            # the reference over the period that just ended: that push + last step's assist,
            # only while the rider steers (module docstring, "saturation and steering")
            steer = push[:, 0] - push[:, 1]  # twice the push half-difference
            steering = np.abs(steer) > 2.0 * db  # |push half-difference| > db
            if self.anti_windup and not np.logical_or.reduce(steering):
                r = self._zeros  # nobody steers: the reference is 0 for every chair
            else:
                last = self._assist_prev
                r = 0.5 * steer + 0.5 * (last[:, 0] - last[:, 1])
                if self.anti_windup:  # the reference only while the rider steers
                    r = np.where(steering, r, 0.0)
                r = np.copysign(np.maximum(np.abs(r) - db, 0.0), r)  # soft threshold: r ∓ db or 0
            a, c, g_w, g_th = self._pn
            wn = self._wn
            self._thn = self._thn + c * wn + g_th * r
            self._wn = a * wn + g_w * r
        self._w_hat, self._th_hat = w_hat, th_hat
        self._assist_prev = assist  # its half-difference is the next step's assist reference
        u = p.stiffness_nm_rad * (self._thn - th_hat) + p.damping_nms * (self._wn - w_hat)
        if not np.logical_and.reduce(np.abs(u) <= self._peak):  # NaN or beyond the clamp
            nan = np.isnan(u)
            if np.logical_or.reduce(nan):  # NaN estimate: no lateral torque
                u = np.where(nan, 0.0, u)
            over = np.abs(u) > self._peak  # what a motor can give: clamp
            if np.logical_or.reduce(over):
                share = np.divide(self._peak, np.abs(u), out=np.ones(u.shape), where=over)
                self._rescale(share, over)
                u = np.where(over, u * share, u)
        self._u = u
        return u[:, None] * _DIFFERENTIAL
