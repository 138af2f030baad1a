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
"""

from __future__ import annotations

from dataclasses import dataclass

from controllers.linear_model import discretize_wheel
from wheelchair_env.errors import check_range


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


class LateralCompensator:
    """Differential torque from the differential-axis estimates (module docstring)."""

    name = "lateral"

    def __init__(self, params: LateralParams | None = None) -> None:
        self.params = params if params is not None else LateralParams()
        # PnΔ discretised, as plain floats (hot path): (a, c, gω, gθ) of
        # linear_model.discretize_wheel, state (ωnΔ, θnΔ)
        self._pn = (1.0, 0.0, 0.0, 0.0)
        self._wn, self._thn = 0.0, 0.0
        self._r_prev = 0.0
        self._deadband = self.params.reference_deadband_nm
        # CΔ = BdΔ + KdΔ/s (the frozen params, bound for the hot path)
        self._kd, self._bd = self.params.stiffness_nm_rad, self.params.damping_nms
        self._started = False

    def reset(self, chair, dt: float) -> None:
        """Discretise PnΔ (ωnΔ, θnΔ) at period dt (s): Jf/2 and Bf/2 + nominal_damping_nms."""
        j = chair.wheel_axis_inertia_kgm2 / 2.0
        b = chair.wheel_axis_damping_nms / 2.0 + self.params.nominal_damping_nms
        self._pn = discretize_wheel(j, b, dt)
        self._wn, self._thn = 0.0, 0.0
        self._r_prev = 0.0
        self._started = False

    def torque(self, estimate, push: tuple[float, float], assist: tuple[float, float]
               ) -> tuple[float, float]:
        """(left, right) torques, N·m, + forward.

        Args:
            estimate: the observer (``omega_diff``, ``theta_diff``).
            push: rider's torques applied over the period that just ended, N·m.
            assist: this step's assistance torques, N·m (applied over the coming period).
        """
        w_hat, th_hat = estimate.omega_diff, estimate.theta_diff
        if not self._started:  # align the nominal model with the chair's first reading
            wn, thn = 0.0, th_hat
            self._started = True
        else:
            # the reference over the period that just ended: that push + last step's assist
            r = 0.5 * (push[0] - push[1]) + self._r_prev
            db = self._deadband
            r = r - db if r > db else (r + db if r < -db else 0.0)
            a, c, g_w, g_th = self._pn
            wn = self._wn
            thn = self._thn + c * wn + g_th * r
            wn = a * wn + g_w * r
        self._wn, self._thn = wn, thn
        self._r_prev = 0.5 * (assist[0] - assist[1])
        u = self._kd * (thn - th_hat) + self._bd * (wn - w_hat)
        if u != u:  # NaN estimate: no lateral torque
            return 0.0, 0.0
        return u, -u
