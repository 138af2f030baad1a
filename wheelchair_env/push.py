"""Rider push models: the hand-rim torque the rider applies (pure numpy, no MuJoCo import).

A push model is called once per control step with the time and the current sensor readings and
returns the (2,) hand-rim torque ``(left, right)``, N·m, + forward; the env applies it to the
wheels and reports it as the ``pushrim_torque`` truth. Scripted models ignore the readings; a
:class:`CallablePush` may use them (a rider who reacts to speed or pitch).

Every model here is picklable (no lambdas stored), so scenarios can be shipped to worker
processes; a :class:`CallablePush` pickles iff its function does.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from wheelchair_core.errors import ConfigError, check_choice, check_range

_array = np.array
_NO_TORQUE = (0.0, 0.0)  # (left, right), N·m

#: Stroke shapes of :class:`PushStrokes`.
PUSH_SHAPES: tuple[str, ...] = ("half-sine", "trapezoid")
#: Upper limit of a scripted peak torque, N·m: the default push-rim sensor full scale
#: (:class:`wheelchair_env.sensors.SensorConfig`); a human does not push harder.
MAX_PEAK_TORQUE_NM = 200.0
#: Upper limit of the left/right steering scales (dimensionless).
MAX_SIDE_SCALE = 3.0


class PushModel(ABC):
    """A rider: maps time and readings to the hand-rim torque."""

    def reset(self, rng: np.random.Generator) -> None:  # noqa: B027 (optional hook)
        """Start an episode. Scripted models are stateless and ignore ``rng``.

        Args:
            rng: the env's generator; the only randomness a model may use.
        """

    @abstractmethod
    def __call__(self, t: float, measured: Mapping[str, np.ndarray]) -> np.ndarray:
        """Hand-rim torque at time ``t``.

        Args:
            t: simulation time, s.
            measured: the sensor readings of this step (see ``SensorSuite.measure``).

        Returns:
            New (2,) float64 array ``(left, right)``, N·m, + forward.
        """

    def torques(self, t: float, measured: Mapping[str, np.ndarray]) -> tuple[float, float]:
        """Hand-rim torque at time ``t`` as two Python floats ``(left, right)``, N·m, + forward.

        The env's per-step call (no array built). The default takes :meth:`__call__`'s
        array; models that compute on floats override it, and their ``__call__`` wraps it.
        """
        left, right = self(t, measured).tolist()
        return left, right


@dataclass(frozen=True)
class NoPush(PushModel):
    """No rider input: the hand-rim torque is always zero."""

    def __call__(self, t: float, measured: Mapping[str, np.ndarray]) -> np.ndarray:
        return np.zeros(2)

    def torques(self, t: float, measured: Mapping[str, np.ndarray]) -> tuple[float, float]:
        return _NO_TORQUE


@dataclass(frozen=True)
class PushStrokes(PushModel):
    """Scripted periodic push strokes, the same on both wheels up to a steering scale.

    Stroke ``k`` (k = 0, 1, ...) starts at ``t_k = start_s + phase_s + k / cadence_hz`` and lasts
    ``push_time_s = push_fraction / cadence_hz``; during it

        τ(t) = peak_torque_nm · shape((t − t_k) / push_time_s) · (left_scale, right_scale)

    and τ = 0 in the recovery phase, before the first stroke, after ``n_strokes`` strokes and
    for ``t >= stop_s`` (the hand leaves the rim at once, even mid-stroke). Shapes on x ∈ [0, 1):
    ``"half-sine"`` sin(πx), impulse per stroke peak·push_time·2/π; ``"trapezoid"`` ramps up over
    ``ramp_fraction`` of the push, holds the peak, ramps down, impulse peak·push_time·(1 −
    ramp_fraction).

    Attributes:
        cadence_hz: strokes per second, Hz. Default 1.0: level propulsion at 0.9-1.8 m/s runs
            at about 0.9-1.2 strokes/s (Boninger et al. 2002, Arch Phys Med Rehabil 83:718;
            review by Vanlandewijck et al. 2001, Sports Med 31:339).
        peak_torque_nm: per-wheel peak hand-rim torque, N·m, in [0, 200]. Default 15: level
            propulsion peaks at roughly 10-25 N·m per wheel (peak rim force 60-100 N on a
            ~0.27 m hand rim), ramps and starts 40+ N·m (same sources).
        push_fraction: fraction of the cycle with the hand on the rim, (0, 1]. Default 0.4:
            the push phase is about 30-45 % of the cycle (Vanlandewijck et al. 2001).
        left_scale: multiplier of the left torque (steering), [0, 3]. Default 1.
        right_scale: multiplier of the right torque (steering), [0, 3]. Default 1.
        start_s: time the rider starts, s (≥ 0). Default 0.5 s: lets the chair settle on its
            wheels after reset before the first push.
        stop_s: time the rider lets go for good, s (> start_s; may be ``inf``, the default).
        phase_s: extra delay of the first stroke, s (≥ 0). Default 0. Equivalent to a later
            ``start_s``; kept apart so that tasks can randomise it within one period.
        shape: ``"half-sine"`` (default: smooth, close to measured torque curves) or
            ``"trapezoid"``.
        ramp_fraction: for ``"trapezoid"`` only, fraction of the push time spent in each ramp,
            (0, 0.5] (0.5 is a triangle). Default 0.25: a rise in ~0.1 s at the default push
            time of 0.4 s.
        n_strokes: stop after this many strokes (integer ≥ 1), or ``None`` (default) for no
            limit.
    """

    cadence_hz: float = 1.0
    peak_torque_nm: float = 15.0
    push_fraction: float = 0.4
    left_scale: float = 1.0
    right_scale: float = 1.0
    start_s: float = 0.5
    stop_s: float = math.inf
    phase_s: float = 0.0
    shape: str = "half-sine"
    ramp_fraction: float = 0.25
    n_strokes: int | None = None

    def __post_init__(self) -> None:
        inf = math.inf
        check_range("cadence_hz", self.cadence_hz, 0.0, inf, "Hz",
                    low_inclusive=False, high_inclusive=False)
        check_range("peak_torque_nm", self.peak_torque_nm, 0.0, MAX_PEAK_TORQUE_NM, "N·m")
        check_range("push_fraction", self.push_fraction, 0.0, 1.0, low_inclusive=False)
        check_range("left_scale", self.left_scale, 0.0, MAX_SIDE_SCALE)
        check_range("right_scale", self.right_scale, 0.0, MAX_SIDE_SCALE)
        check_range("start_s", self.start_s, 0.0, inf, "s", high_inclusive=False)
        check_range("stop_s", self.stop_s, self.start_s, inf, "s", low_inclusive=False)
        check_range("phase_s", self.phase_s, 0.0, inf, "s", high_inclusive=False)
        check_choice("shape", self.shape, PUSH_SHAPES)
        check_range("ramp_fraction", self.ramp_fraction, 0.0, 0.5, low_inclusive=False)
        n = self.n_strokes
        if n is not None and (isinstance(n, bool) or not isinstance(n, int) or n < 1):
            raise ConfigError("n_strokes", n, "None or an integer ≥ 1")
        object.__setattr__(self, "_arrays", StrokeArrays((self,)))  # a batch of one

    @classmethod
    def single(
        cls,
        peak_torque_nm: float,
        start_s: float,
        duration_s: float,
        *,
        shape: str = "half-sine",
        left_scale: float = 1.0,
        right_scale: float = 1.0,
    ) -> PushStrokes:
        """One stroke of ``duration_s`` seconds starting at ``start_s`` (e.g. a hard push that
        lifts the casters).

        Args:
            peak_torque_nm: per-wheel peak, N·m.
            start_s: stroke start, s.
            duration_s: hand-on-rim time, s (> 0).
            shape: stroke shape, see :data:`PUSH_SHAPES`.
            left_scale: left multiplier, [0, 3].
            right_scale: right multiplier, [0, 3].
        """
        check_range("duration_s", duration_s, 0.0, math.inf, "s",
                    low_inclusive=False, high_inclusive=False)
        return cls(cadence_hz=1.0 / float(duration_s), peak_torque_nm=peak_torque_nm,
                   push_fraction=1.0, left_scale=left_scale, right_scale=right_scale,
                   start_s=start_s, shape=shape, n_strokes=1)

    @property
    def period_s(self) -> float:
        """Stroke period 1/cadence_hz, s."""
        return 1.0 / float(self.cadence_hz)

    @property
    def push_time_s(self) -> float:
        """Hand-on-rim time of one stroke, push_fraction/cadence_hz, s."""
        return float(self.push_fraction) * self.period_s

    def __call__(self, t: float, measured: Mapping[str, np.ndarray]) -> np.ndarray:
        return stroke_torques(self._arrays, np.array([t], dtype=np.float64))[0]

    def torques(self, t: float, measured: Mapping[str, np.ndarray]) -> tuple[float, float]:
        left, right = self(t, measured).tolist()
        return left, right


class StrokeArrays:
    """The parameters of n :class:`PushStrokes` riders as arrays, for :func:`stroke_torques`.

    Attributes:
        t0: (n,) first stroke start, start_s + phase_s, s.
        stop: (n,) stop_s, s.
        period: (n,) stroke period 1/cadence_hz, s.
        push_time: (n,) hand-on-rim time of a stroke, s.
        n_max: (n,) number of strokes (inf: no limit).
        peak: (n,) peak torque, N·m.
        trapezoid: (n,) bool, the trapezoid shape (else the half-sine).
        ramp: (n,) ramp_fraction of the trapezoid.
        scales: (n, 2) left and right scale.
    """

    _FIELDS = ("t0", "stop", "period", "push_time", "n_max", "peak", "trapezoid", "ramp",
               "scales")

    def __init__(self, strokes: Sequence[PushStrokes]) -> None:
        period = np.array([1.0 / float(p.cadence_hz) for p in strokes])
        self.t0 = np.array([float(p.start_s) + float(p.phase_s) for p in strokes])
        self.stop = np.array([float(p.stop_s) for p in strokes])
        self.period = period
        self.push_time = np.array([float(p.push_fraction) for p in strokes]) * period
        self.n_max = np.array([math.inf if p.n_strokes is None else float(p.n_strokes)
                               for p in strokes])
        self.peak = np.array([float(p.peak_torque_nm) for p in strokes])
        self.trapezoid = np.array([p.shape == "trapezoid" for p in strokes])
        self.ramp = np.array([float(p.ramp_fraction) for p in strokes])
        self.scales = np.array([[float(p.left_scale), float(p.right_scale)] for p in strokes])
        self._summarise()

    def put(self, i: int, strokes: PushStrokes) -> None:
        """Make row ``i`` the parameters of ``strokes``."""
        one = strokes._arrays
        for name in self._FIELDS:
            getattr(self, name)[i] = getattr(one, name)[0]
        self._summarise()

    def _summarise(self) -> None:
        # which parts of the formula some rider needs (the others hold for every rider)
        self.any_trapezoid = bool(self.trapezoid.any())
        self.any_stop = bool(np.isfinite(self.stop).any())
        self.any_limit = bool(np.isfinite(self.n_max).any())


def stroke_torques(p: StrokeArrays, t: np.ndarray) -> np.ndarray:
    """Hand-rim torques of n :class:`PushStrokes` riders (its formula; one row each).

    Args:
        p: the riders' parameters.
        t: (n,) each rider's time, s (or times of a batch of one rider, broadcast).

    Returns:
        New (n, 2) float64 array (left, right), N·m, + forward.
    """
    # stroke k = ⌊(t − t0) / period⌋ (negative before the first), r s into it
    k, r = np.divmod(t - p.t0, p.period)
    on = (k >= 0.0) & (r < p.push_time)
    if p.any_limit:
        on &= k < p.n_max
    if p.any_stop:
        on &= t < p.stop
    x = r / p.push_time
    shape = np.sin(np.pi * x)
    if p.any_trapezoid:
        ramps = np.minimum(np.minimum(1.0, x / p.ramp), (1.0 - x) / p.ramp)
        shape = np.where(p.trapezoid, ramps, shape)
    tau = np.where(on, p.peak * shape, 0.0)
    return tau[:, None] * p.scales


@dataclass(frozen=True)
class CallablePush(PushModel):
    """Wraps a user function ``fn(t, measured) -> array-like (2,)``, N·m, + forward.

    The output is checked on every call (shape (2,), finite) and copied. If ``fn`` has a
    ``reset(rng)`` method it is called by :meth:`reset`.

    Attributes:
        fn: the function; the model pickles iff ``fn`` does.
    """

    fn: Callable[[float, Mapping[str, np.ndarray]], Any]

    def __post_init__(self) -> None:
        if not callable(self.fn):
            raise ConfigError("fn", self.fn, "a callable fn(t, measured) -> array-like (2,)")

    def reset(self, rng: np.random.Generator) -> None:
        """Forward to ``fn.reset(rng)`` when ``fn`` has one."""
        hook = getattr(self.fn, "reset", None)
        if callable(hook):
            hook(rng)

    def __call__(self, t: float, measured: Mapping[str, np.ndarray]) -> np.ndarray:
        raw = self.fn(t, measured)
        try:
            out = np.array(raw, dtype=np.float64)
        except (TypeError, ValueError) as e:
            raise ValueError(
                f"push function {self.fn!r} returned {raw!r} at t = {t}; expected 2 numbers "
                "(left, right hand-rim torque, N·m)"
            ) from e
        if out.shape != (2,):
            raise ValueError(
                f"push function {self.fn!r} returned shape {out.shape} at t = {t}; expected (2,) "
                "(left, right hand-rim torque, N·m)"
            )
        if not (math.isfinite(out[0]) and math.isfinite(out[1])):
            raise ValueError(f"push function {self.fn!r} returned non-finite torque {out} "
                             f"at t = {t}")
        return out


SPEED_PERCEPTION_TIME_S = 0.3
"""Time constant of a rider's speed perception, s: a person judges speed over a few hundred
milliseconds (visual flow), far longer than one control step."""

#: Upper limit of a :class:`CruisingRider`'s target speed, m/s: above a running pace, beyond
#: what anyone pushes a manual chair to in daily use.
MAX_CRUISE_SPEED_M_S = 3.0


class CruisingRider(PushModel):
    """Periodic strokes that the rider skips while already going fast enough.

    A scripted :class:`PushStrokes` rider never stops adding energy: with assistance and the
    chair's low rolling drag it speeds up without bound. This rider, like a real one, takes the
    stroke due at ``t_k`` only if the speed it perceives then is below ``target_speed_m_s``.
    Perceived speed: the finite difference of the mean encoder reading, low-passed with
    :data:`SPEED_PERCEPTION_TIME_S` (first order, gain ``min(1, Δt / T)`` per reading), times
    ``wheel_radius_m``. A reading that is missing or not finite is skipped. The state (perceived
    speed, current stroke and whether it is taken) is cleared by :meth:`reset`.

    Args:
        target_speed_m_s: cruising speed, m/s, (0, 3]. Default 1.0 m/s: comfortable manual
            wheelchair speed on level ground is 0.9-1.3 m/s (Boninger et al. 2002).
        wheel_radius_m: the wheel radius the rider's sense of speed uses, m, [0.1, 0.5].
            Default 0.305 (the default 24-inch wheel); the rider's estimate, not the model's.
        **strokes: :class:`PushStrokes` fields (cadence, peak torque, start, …).
    """

    def __init__(self, target_speed_m_s: float = 1.0, wheel_radius_m: float = 0.305,
                 **strokes: Any) -> None:
        check_range("target_speed_m_s", target_speed_m_s, 0.0, MAX_CRUISE_SPEED_M_S, "m/s",
                    low_inclusive=False)
        check_range("wheel_radius_m", wheel_radius_m, 0.1, 0.5, "m")
        self.strokes = PushStrokes(**strokes)
        self.target_speed_m_s = float(target_speed_m_s)
        self.wheel_radius_m = float(wheel_radius_m)
        self.reset(None)

    def __repr__(self) -> str:
        return (f"CruisingRider(target_speed_m_s={self.target_speed_m_s}, "
                f"wheel_radius_m={self.wheel_radius_m}, strokes={self.strokes!r})")

    @property
    def perceived_speed_m_s(self) -> float:
        """The rider's current speed estimate, m/s, + forward."""
        return self._speed

    def reset(self, rng: np.random.Generator | None) -> None:
        """Forget the perceived speed and the stroke decisions (``rng`` is not used)."""
        self._last: tuple[float, float] | None = None  # (t, mean encoder angle)
        self._speed = 0.0
        self._stroke = -1
        self._take = False

    def __call__(self, t: float, measured: Mapping[str, np.ndarray]) -> np.ndarray:
        return _array(self.torques(t, measured))

    def torques(self, t: float, measured: Mapping[str, np.ndarray]) -> tuple[float, float]:
        enc = measured.get("encoder")
        if enc is not None:
            e0, e1 = enc.tolist()
            theta = 0.5 * (e0 + e1)
            if math.isfinite(theta):
                last = self._last
                if last is not None and t > last[0]:
                    dt = t - last[0]
                    v = (theta - last[1]) / dt * self.wheel_radius_m
                    self._speed += min(1.0, dt / SPEED_PERCEPTION_TIME_S) * (v - self._speed)
                self._last = (t, theta)
        s = self.strokes
        t0 = s.start_s + s.phase_s
        k = int((t - t0) // s.period_s) if t >= t0 else -1
        if k != self._stroke:
            self._stroke = k
            self._take = self._speed < self.target_speed_m_s
        return s.torques(t, measured) if self._take else _NO_TORQUE


PUSH_NAMES: tuple[str, ...] = ("none", "default", "strokes")


def make_push(spec: str | PushModel | Callable[..., Any] | None) -> PushModel:
    """Build a push model from a name, a model or a function.

    Args:
        spec: ``"none"`` → :class:`NoPush`; ``None``, ``"default"`` or ``"strokes"`` →
            ``PushStrokes()``; a :class:`PushModel` is returned unchanged; any other callable
            is wrapped in :class:`CallablePush`.

    Raises:
        ConfigError: unknown name or type; the message lists the allowed values.
    """
    if isinstance(spec, PushModel):
        return spec
    if spec is None:
        return PushStrokes()
    if isinstance(spec, str):
        if spec in ("default", "strokes"):
            return PushStrokes()
        if spec == "none":
            return NoPush()
    elif callable(spec):
        return CallablePush(spec)
    raise ConfigError("push", spec, "one of " + ", ".join(repr(n) for n in PUSH_NAMES)
                      + ", None, a PushModel or a callable fn(t, measured) -> (2,)")
