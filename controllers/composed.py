"""The paper's controller, assembled from replaceable parts (observer, assistance, compensators).

    motor torque = assist + Σ compensators, clipped to ±peak_motor_torque_nm per wheel.

**[decision] the anti-tip gate on the compensators.** The α law (eq. 9) protects only the
assistance; the paper studies it and the gravity compensator separately. Combined, the
compensator undid it: in a caster lift the real wheels accelerate less than the nominal model
Pn driven by the push, so C(Pn r − ω̂f) adds *forward* torque, whose reaction pitches the frame
further nose-up; held at a curb the same loop amplifies the push by up to Bd/B ≈ 44. Measured
on the 1:12 ramp with 30 N·m strokes (``WheelchairHillClimb-v0``): +6…+22 N·m per wheel in
region C with α = 0, 3 of 3 seeds tipped. So the law's safety factor s ∈ [0, 1], eq. 9's
normalised value exp(β ω̂p/φ̂) (= α/α_max, but defined for α_max = 0 too: 0 at or past the
balance point; :attr:`PowerAssist.safety`; with a constant ratio, which has none, the
``gate_law``'s) scales the *forward* part of each wheel's compensation
(Σ compensators, per wheel); braking (negative) compensation passes unchanged, since it pitches
the frame nose-down. Reason for this choice over a separate φ̂ limit: s is already the
controller's one statement of "how close to the balance point, how fast", from the same φ̂, ω̂p
and β, so assistance and compensation fade together and β still sets the trade-off; in normal
stance (ω̂p ≈ 0) s ≈ 1 and eq. 11 is untouched. ``gate_compensators=False`` restores the
ungated sum (the paper's parts side by side). The recorded ``torque_gravity`` and
``torque_lateral`` are the applied values (gate, speed limit and motor room below), and so
is ``torque_assist`` (clipped to ± peak; ``torque_assist_commanded`` is eq. 8's value): the
three add up to ``torque_total`` per wheel.

**[decision] the assisted-speed limit on the compensators.** The speed limit of the unit
(:class:`~controllers.assistance.AssistSpeedLimit`) tapers the assistance above 1.2 m/s to 0 at
1.67 m/s. On level ground the 2-DOF gravity compensator is assistance too: its nominal model
Pn = 1/(Jf s + Bf) has only the bearing damping Bf ≈ 1 N·m·s/rad, so the rider's strokes alone
(≈ 7.6 N·m mean) give Pn a speed of ≈ 2.3 m/s and C(Pn r − ω̂f) makes up the chair's rolling
losses toward it. So each wheel's compensation that drives *along the motion*
(compensation · v > 0) is multiplied by the same factor g(v); compensation against the motion
(gravity braking on a descent, a chair rolling back on a climb) is never cut. With the anti-tip
gate, forward compensation of a forward-rolling chair is scaled by s·g.

**[decision] motor room and the applied compensation.** After the motor clip (±peak per wheel)
the assistance has priority: the compensation a wheel actually receives is the clipped total
minus the clipped assist, shared among the compensators in proportion to their (gated) torques.
Each compensator that has an ``applied(left, right)`` method is told what the *hard* limits
left of it (speed limit and motor room; only on steps where they cut), so that its internal
model can track it (anti-windup, see :mod:`controllers.gravity`). The anti-tip gate is not
reported: it is a deliberate scaling, and in normal stance the gyro noise on ω̂p keeps
s = α/α_max at ≈ 0.9-1; a nominal model that tracked that small persistent cut leaked toward
the measured speed, and on the 5° ramp the chair crept back at 0.87 rad/s instead of
d/(B+Bd) = 0.64 (measured).

Timing. At step k the observation holds the sensors at t_k and the push applied over
[t_{k−1}, t_k]; the observer is advanced with the total torque of that period (that push plus the
motor torque commanded at step k−1, as clipped here), then the parts compute the torque held
over [t_k, t_{k+1}].
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Protocol

import numpy as np

from controllers.assistance import PowerAssist
from controllers.base import Controller, ControllerRecord
from controllers.measurements import read_signals
from controllers.observer import KalmanObserver
from controllers.phase_plane import balance_offset, region
from controllers.speed import EncoderSpeed, ObserverSpeed, SpeedSource
from wheelchair_env.errors import ConfigError

_NAN = float("nan")
_array = np.array


class Compensator(Protocol):
    """A torque added to the assistance from the observer's estimate."""

    name: str

    def reset(self, chair, dt: float) -> None:
        """Prepare for ``chair`` at period ``dt`` (s)."""

    def torque(self, estimate, push: tuple[float, float], assist: tuple[float, float]
               ) -> tuple[float, float]:
        """(left, right) torque, N·m, + forward, from the estimate, the measured push (applied
        over the period that just ended) and this step's assistance (the 2-DOF reference).

        A compensator may also define ``applied(left, right)``: called after each
        :meth:`torque` with what the motors actually deliver of it, N·m (module docstring)."""


class PaperController(Controller):
    """Observer + assistance + compensators (SPEC §3-§6).

    Args:
        observer: the estimator, or None (then the assistance law gets no estimate and no
            compensator may be used).
        assistance: eq. 8 with a ratio law.
        compensators: e.g. ``[GravityCompensator(), LateralCompensator()]``; each has a ``name``
            (``"gravity"`` and ``"lateral"`` are recorded separately).
        gate_compensators: scale each wheel's forward compensation by the assistance's safety
            factor α/α_max (module docstring). Default True.
        speed: the unit's speed source for the assisted-speed limit; None (default) picks
            :class:`~controllers.speed.ObserverSpeed` with an observer, else
            :class:`~controllers.speed.EncoderSpeed`. Unused when the assistance has no limit.
        gate_law: a ratio law whose ``safety`` the gate uses instead of the assistance's, or
            None (default: the assistance's). The factory's ``law="constant"`` passes eq. 9
            (:class:`~controllers.assistance.PhasePlaneRatio`): a constant ratio ignores
            pitch, and its safety of 1 would let the compensators drive the chair over the
            balance point.

    Where the optional C extension was built, :meth:`torques` runs each step in C
    (:mod:`controllers.compiled`: the same numbers bit for bit, on the parts' own state) for
    the set-ups it covers; :attr:`kernel_in_use` says whether it does.
    """

    def __init__(self, observer: KalmanObserver | None, assistance: PowerAssist,
                 compensators: Sequence[Compensator] = (), gate_compensators: bool = True,
                 speed: SpeedSource | None = None, gate_law=None) -> None:
        if observer is None and compensators:
            raise ConfigError("compensators", [c.name for c in compensators],
                              "none without an observer")
        self.observer = observer
        self.assistance = assistance
        self.compensators = tuple(compensators)
        self._gate = gate_compensators
        if speed is None:
            speed = ObserverSpeed() if observer is not None else EncoderSpeed()
        self.speed = speed
        if gate_law is not None and not hasattr(gate_law, "safety"):
            raise ConfigError("gate_law", gate_law, "a ratio law with a safety attribute "
                              "(e.g. PhasePlaneRatio) or None")
        self.gate_law = gate_law
        self._limited = assistance.speed_limit is not None
        self._applied = tuple(getattr(c, "applied", None) for c in self.compensators)
        self._speed_cut = tuple(getattr(c, "reports_speed_limit", True)
                                for c in self.compensators)
        self._v = float("nan")
        self._chair = None
        self._peak = 0.0
        self._prev = (0.0, 0.0)
        self._last = ()
        self._kernel = None  # the compiled step (controllers.compiled), built at reset
        self._use_kernel = True

    def reset(self, chair, dt: float) -> None:
        """Reset every part for ``chair`` at period ``dt`` (s)."""
        self._chair = chair
        self._peak = chair.peak_motor_torque_nm
        if self.observer is not None:
            self.observer.reset(chair, dt)
        self.assistance.reset(chair, dt)
        if self.gate_law is not None:
            self.gate_law.reset(chair)
        self.speed.reset(chair, dt)
        for c in self.compensators:
            c.reset(chair, dt)
        self._v = float("nan")
        self._prev = (0.0, 0.0)
        self._last = ()
        self._rebuild_kernel()

    @property
    def gate_compensators(self) -> bool:
        """Whether each wheel's forward compensation is scaled by the safety factor (module
        docstring); setting it takes effect at the next step."""
        return self._gate

    @gate_compensators.setter
    def gate_compensators(self, on: bool) -> None:
        self._gate = on
        self._rebuild_kernel()

    @property
    def kernel_in_use(self) -> bool:
        """True when :meth:`torques` runs the compiled step (:mod:`controllers.compiled`), with
        the Python path for any step it hands back; False on the Python path alone. Same
        numbers bit for bit either way. Set False to run the Python path; setting True (the
        default) after a reset raises RuntimeError where the kernel was not built or does
        not cover this set-up (before the first reset it takes effect there). To time the
        Python path, switch the kernel off before the first reset: building it materialises
        the parts' instance dicts, and CPython's attribute access is slower on those (≈ 1.8×
        for the Python path's ``act()``; what runs without a C compiler never pays it)."""
        return self._kernel is not None

    @kernel_in_use.setter
    def kernel_in_use(self, on: bool) -> None:
        if not isinstance(on, bool):
            raise ConfigError("kernel_in_use", on, "True or False")
        self._use_kernel = on
        self._rebuild_kernel()
        if on and self._kernel is None and self._chair is not None:
            from controllers import compiled

            raise RuntimeError("the controller kernel cannot run: "
                               + compiled.unsupported(self))

    def _rebuild_kernel(self) -> None:
        """Build the compiled step for the current set-up (None where it does not cover it,
        when switched off, or before the first reset)."""
        self._kernel = None
        if self._use_kernel and self._chair is not None:
            from controllers import compiled

            self._kernel = compiled.build(self)

    def __getstate__(self) -> dict:
        """Pickle without the kernel (a C object); :meth:`__setstate__` builds it again."""
        state = self.__dict__.copy()
        state["_kernel"] = None
        return state

    def __setstate__(self, state: dict) -> None:
        state.setdefault("_use_kernel", True)
        if "gate_compensators" in state:  # pickled before gate_compensators was a property
            state["_gate"] = state.pop("gate_compensators")
        self.__dict__.update(state)
        self._rebuild_kernel()

    def act(self, observation: Mapping[str, np.ndarray]) -> np.ndarray:
        """Motor torques (left, right), N·m, + forward, as a float64 array (:meth:`torques`)."""
        return _array(self.torques(observation))

    def torques(self, observation: Mapping[str, np.ndarray]) -> tuple[float, float]:
        """Motor torques (left, right), N·m, + forward, as Python floats.

        Hot path on plain floats: no per-step dataclass, dict or array; :attr:`record` builds
        the snapshot from what is kept here only when it is read. With the compiled step
        (:attr:`kernel_in_use`) this runs in C; a step it hands back runs below.
        """
        kernel = self._kernel
        if kernel is not None:
            out = kernel(observation)
            if out is not None:
                return out
        w, el, er, a, pl, pr, push_missing = read_signals(observation)
        est = self.observer
        if est is not None:
            prev_l, prev_r = self._prev
            tl, tr = pl + prev_l, pr + prev_r
            est.step_values(w, el, er, a, tl + tr, 0.5 * (tl - tr))
        push = (pl, pr)
        v = self._v = self.speed.update(el, er, est) if self._limited else _NAN
        pa = self.assistance
        assist = pa.torque(push, est, v)
        comps = []
        sl = sr = 0.0
        for c in self.compensators:
            t = c.torque(est, push, assist)
            comps.append(t)
            sl += t[0]
            sr += t[1]
        gl = gr = 1.0  # anti-tip gate
        if self._gate and (sl > 0.0 or sr > 0.0):
            gate_law = self.gate_law
            if gate_law is None:
                s = pa.safety
            else:
                gate_law.ratio(est)
                s = gate_law.safety
            gl = s if sl > 0.0 else 1.0
            gr = s if sr > 0.0 else 1.0
        hl = hr = 1.0  # hard limits: speed limit, motor room (reported to the compensators)
        if self._limited:
            g = pa.speed_factor
            if g < 1.0:  # along the motion (or unknown speed): tapered like the assistance
                if not sl * v < 0.0:
                    hl = g
                if not sr * v < 0.0:
                    hr = g
        al, ar = assist
        ul = al + gl * hl * sl
        ur = ar + gr * hr * sr
        peak = self._peak
        cl_ = peak if ul > peak else (-peak if ul < -peak else ul)
        cr_ = peak if ur > peak else (-peak if ur < -peak else ur)
        saturated = cl_ != ul or cr_ != ur
        ml = mr = 1.0  # share of the compensation the motors deliver (motor room)
        if saturated:
            ml = _delivered(cl_, al, gl * hl * sl, peak)
            mr = _delivered(cr_, ar, gr * hr * sr, peak)
            hl *= ml
            hr *= mr
        if hl != 1.0 or hr != 1.0:
            motor_cut = saturated and (ml != 1.0 or mr != 1.0)
            for hook, speed_cut, (cl, cr) in zip(self._applied, self._speed_cut, comps,
                                                 strict=True):
                if hook is not None:
                    if speed_cut:
                        hook(hl * cl, hr * cr)
                    elif motor_cut:
                        hook(ml * cl, mr * cr)
        self._prev = out = (cl_, cr_)
        self._last = (push_missing, assist, comps, gl, hl, gr, hr, saturated)
        return out

    @property
    def record(self) -> ControllerRecord:
        """Snapshot built on demand (cheap ``act()``, logging pays only when it reads)."""
        if not self._last:
            return ControllerRecord()
        push_missing, assist, torques, gl, hl, gr, hr, saturated = self._last
        gl *= hl  # the factor on each wheel's compensation, as applied
        gr *= hr
        peak = self._peak
        al, ar = assist  # the assistance has priority: delivered = clipped to ± peak
        delivered = (peak if al > peak else (-peak if al < -peak else al),
                     peak if ar > peak else (-peak if ar < -peak else ar))
        comps = {c.name: (gl * t[0], gr * t[1])
                 for c, t in zip(self.compensators, torques, strict=True)}
        extra = {}
        missing = (False, False, False)
        est = self.observer
        if est is not None:
            phi = balance_offset(est.theta_p, self._chair.theta_tip_rad)
            extra = dict(theta_p=est.theta_p, omega_p=est.omega_p, omega_f=est.omega_f,
                         d_p=est.d_p, d_f=est.d_f, d_wheels=est.d_wheels, phi=phi,
                         region=region(phi, est.omega_p, self._chair.k_rad_s))
            missing = est.missing
        return ControllerRecord(
            alpha=self.assistance.alpha,
            speed_m_s=self._v,
            speed_factor=self.assistance.speed_factor,
            gate=(gl, gr),
            torque_assist=delivered,
            torque_assist_commanded=assist,
            torque_gravity=comps.get("gravity", (0.0, 0.0)),
            torque_lateral=comps.get("lateral", (0.0, 0.0)),
            torque_total=self._prev,
            saturated=saturated,
            missing=(*missing, push_missing),
            **extra,
        )


def _delivered(total: float, assist: float, comp: float, peak: float) -> float:
    """Share in [0, 1] of a wheel's compensation ``comp`` (N·m) that the clipped ``total`` (N·m)
    delivers once the assistance, itself clipped to ±``peak`` (N·m), has had its part."""
    if comp == 0.0:
        return 1.0
    a = peak if assist > peak else (-peak if assist < -peak else assist)
    f = (total - a) / comp
    return 0.0 if f < 0.0 else (1.0 if f > 1.0 else f)
