"""The paper's controller, assembled from replaceable parts (observer, assistance, compensators).

    motor torque = assist + Σ compensators, clipped to ±peak_motor_torque_nm per wheel (N·m).

Each wheel's forward compensation is scaled by the α law's safety factor s ∈ [0, 1] (the
anti-tip gate) and, along the motion, by the assisted-speed limit's g(v); after the motor clip
the assistance has priority and the compensators share the room left, each told what the hard
limits left of it (``applied``). At step k the observer is advanced with the total torque of
the period that just ended (the push measured now plus the motor torque commanded at k − 1);
the parts then compute the torque held over [t_k, t_{k+1}]. Each decision, its reason and its
measurements: ``docs/controllers.md``, "composed.py".
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Protocol

import numpy as np

from controllers.assistance import PowerAssist
from controllers.base import Controller, ControllerRecord
from controllers.batch_math import as_chairs, per_chair
from controllers.measurements import read_signals
from controllers.observer import KalmanObserver, axis_torques
from controllers.phase_plane import balance_offset, region
from controllers.speed import EncoderSpeed, ObserverSpeed, SpeedSource
from wheelchair_core.errors import ConfigError


class Compensator(Protocol):
    """A torque added to the assistance from the observer's estimate, for N chairs."""

    name: str

    def reset(self, chair, dt: float) -> None:
        """Prepare for ``chair`` (one or a sequence of N) at period ``dt`` (s)."""

    def torque(self, estimate, push: np.ndarray, assist: np.ndarray) -> np.ndarray:
        """(N, 2) (left, right) torque, N·m, + forward, from the estimate, the measured push
        (N, 2) (applied over the period that just ended) and this step's assistance (N, 2)
        (the 2-DOF reference).

        A compensator may also define ``applied(left, right)``: called after each
        :meth:`torque` with what the motors actually deliver of it, N·m, (N,) each (module
        docstring); a chair given its whole torque must be left unchanged by it."""


class PaperController(Controller):
    """Observer + assistance + compensators (SPEC §3-§6), for one chair or a batch.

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

    Attributes:
        gate_compensators: whether the anti-tip gate is on (may be changed between steps).
    """

    def __init__(self, observer: KalmanObserver | None, assistance: PowerAssist,
                 compensators: Sequence[Compensator] = (), gate_compensators: bool = True,
                 speed: SpeedSource | None = None, gate_law=None) -> None:
        if observer is None and compensators:
            raise ConfigError("compensators", [c.name for c in compensators],
                              "none without an observer")
        self.observer = observer
        self._update_wheels = None  # the observer's update_wheels, if it has one (at reset)
        self.assistance = assistance
        self.compensators = tuple(compensators)
        self.gate_compensators = gate_compensators
        if speed is None:
            speed = ObserverSpeed() if observer is not None else EncoderSpeed()
        self.speed = speed
        if gate_law is not None and not hasattr(gate_law, "safety"):
            raise ConfigError("gate_law", gate_law, "a ratio law with a safety attribute "
                              "(e.g. PhasePlaneRatio) or None")
        self.gate_law = gate_law
        self._limited = assistance.speed_limit is not None
        self._batched = False
        self._n = 0  # chairs; 0 before the first reset
        self._theta_tip = self._k = np.zeros(0)
        self._wheel_limits = (np.zeros((0, 1)), np.zeros((0, 1)))  # (−peak, peak), N·m
        self._prev = np.zeros((0, 2))
        self._none_saturated = np.zeros(0, dtype=bool)
        self._last: tuple | None = None

    def reset(self, chair, dt: float) -> None:
        """Reset every part for ``chair`` (one ChairSummary, or a sequence of N) at period
        ``dt`` (s)."""
        chairs, self._batched = as_chairs(chair)
        self._n = len(chairs)
        self._theta_tip = per_chair(chairs, "theta_tip_rad")
        self._k = per_chair(chairs, "k_rad_s")
        peak = per_chair(chairs, "peak_motor_torque_nm")[:, None]
        self._wheel_limits = (-peak, peak)  # each wheel's motor, N·m, (N, 1)
        if self.observer is not None:
            self.observer.reset(chair, dt)
        self._update_wheels = getattr(self.observer, "update_wheels", None)
        self.assistance.reset(chair, dt)
        if self.gate_law is not None:
            self.gate_law.reset(chair)
        self.speed.reset(chair, dt)
        for c in self.compensators:
            c.reset(chair, dt)
        self._prev = np.zeros((self._n, 2))
        self._none_saturated = np.zeros(self._n, dtype=bool)  # shared, never written into
        self._last = None

    @property
    def batched(self) -> bool:
        """Whether the last reset was with a sequence of chairs."""
        return self._batched

    def act(self, observation: Mapping[str, np.ndarray]) -> np.ndarray:
        """Motor torques (left, right), N·m, + forward: (2,) unbatched, (N, 2) batched.

        Raises:
            RuntimeError: before the first :meth:`reset`.
            ValueError: for an observation of the other kind (unbatched after a batched reset
                with N > 1, or the reverse).
        """
        if self._n == 0:
            raise RuntimeError("PaperController.act before reset(chair, dt)")
        sig = read_signals(observation, self._n, self._batched)
        push = sig.push
        est = self.observer
        if est is not None:
            # the torque of the period that just ended: that push + the motor command held
            if self._update_wheels is not None:
                self._update_wheels(sig.gyro_pitch_rate, sig.encoder, sig.accel_forward,
                                    push + self._prev)
            else:  # an observer with update() only
                est.update(sig.gyro_pitch_rate, sig.encoder, sig.accel_forward,
                           *axis_torques(push + self._prev))
        speed = self.speed.update(sig.encoder, est) if self._limited else np.nan
        pa = self.assistance
        assist = pa.torque(push, est, speed)
        low, high = self._wheel_limits
        parts = [c.torque(est, push, assist) for c in self.compensators]
        gate = hard = room = 1.0
        if not parts:
            wanted = assist
            if pa.limiting:  # recorded: g(v) on the (zero) compensation, as with parts
                hard = pa.speed_factor[:, None]
        else:
            comp = parts[0] if len(parts) == 1 else sum(parts[1:], parts[0])
            # the anti-tip gate: forward compensation times the safety factor s
            if self.gate_compensators:
                if self.gate_law is None:
                    safety = pa.safety
                else:
                    self.gate_law.ratio(est)
                    safety = self.gate_law.safety
                gate = np.where(comp > 0.0, safety[:, None], 1.0)
            # hard limits (reported to the compensators): the speed limit along the motion
            # (or at an unknown speed; only where it cuts: g < 1 for some chair) ...
            if pa.limiting:
                hard = np.where(comp * speed[:, None] < 0.0, 1.0, pa.speed_factor[:, None])
                gated = gate * hard * comp
            else:
                gated = gate * comp
            wanted = assist + gated
        total = np.minimum(np.maximum(wanted, low), high)
        cut = total != wanted
        saturated = self._none_saturated
        if np.logical_or.reduce(cut, axis=None):
            saturated = cut[:, 0] | cut[:, 1]
            if parts:
                # ... and the motor room: the share of the compensation the motors deliver
                # once the assistance, itself clipped to ± peak, has had its part (only on a
                # saturated chair)
                given = np.minimum(np.maximum(assist, low), high)
                share = np.divide(total - given, gated, out=np.ones((self._n, 2)),
                                  where=gated != 0.0)
                room = np.where(saturated[:, None], np.minimum(np.maximum(share, 0.0), 1.0),
                                1.0)
                hard = hard * room
        if parts and not isinstance(hard, float) and np.logical_or.reduce(hard != 1.0,
                                                                          axis=None):
            for c, part in zip(self.compensators, parts, strict=True):
                applied = getattr(c, "applied", None)
                if applied is None:
                    continue
                # the gravity compensator is told of both hard limits, the lateral one only of
                # the motor room (its reports_speed_limit); a chair not cut is told its torque
                factor = hard if getattr(c, "reports_speed_limit", True) else room
                delivered = factor * part
                applied(delivered[:, 0], delivered[:, 1])
        self._prev = total
        self._last = (sig.push_missing, assist, parts, gate, hard, saturated, speed)
        return total.copy() if self._batched else total[0].copy()  # ours stays ours

    @property
    def record(self) -> ControllerRecord:
        """Snapshot of the last :meth:`act`, built when read (see :class:`ControllerRecord`
        for the unbatched and batched forms)."""
        if self._last is None:
            return ControllerRecord()
        push_missing, assist, parts, gate, hard, saturated, speed = self._last
        n = self._n
        # the factor on each wheel's compensation, as applied
        factor = np.broadcast_to(gate * hard, (n, 2))
        low, high = self._wheel_limits
        applied = {c.name: factor * part
                   for c, part in zip(self.compensators, parts, strict=True)}
        zeros = np.zeros((n, 2))
        fields = dict(
            alpha=self.assistance.alpha,
            speed_m_s=np.broadcast_to(speed, (n,)),
            speed_factor=self.assistance.speed_factor,
            gate=factor,
            torque_assist=np.minimum(np.maximum(assist, low), high),  # delivered first
            torque_assist_commanded=assist,
            torque_gravity=applied.get("gravity", zeros),
            torque_lateral=applied.get("lateral", zeros),
            torque_total=self._prev,
            saturated=saturated,
        )
        est = self.observer
        if est is not None:
            x = est.state.reshape(n, 6)
            theta_p, omega_p = x[:, 2], x[:, 0]
            phi = balance_offset(theta_p, self._theta_tip)
            fields.update(theta_p=theta_p, omega_p=omega_p, omega_f=x[:, 1], d_p=x[:, 4],
                          d_f=x[:, 5], d_wheels=np.reshape(est.d_wheels, (n, 2)), phi=phi,
                          region=np.asarray(region(phi, omega_p, self._k)))
            missing = np.reshape(est.missing, (n, 3))
        else:  # no estimate: NaN, and no region
            nan = np.full(n, np.nan)
            fields.update(theta_p=nan, omega_p=nan, omega_f=nan, d_p=nan, d_f=nan,
                          d_wheels=np.full((n, 2), np.nan), phi=nan, region=np.full(n, ""))
            missing = np.zeros((n, 3), dtype=bool)
        fields["missing"] = np.concatenate((missing, push_missing[:, None]), axis=1)
        return ControllerRecord.from_batch(fields, self._batched)
