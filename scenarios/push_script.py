"""Push scripts of scenarios: tables → one picklable push model (sum of the entries)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from wheelchair_env.errors import ConfigError
from wheelchair_env.push import NoPush, PushModel, PushStrokes

PUSH_TYPES: tuple[str, ...] = ("strokes", "single", "cruise", "none")
"""``strokes``: :class:`PushStrokes` fields; ``single``: one stroke (``peak_torque_nm``,
``start_s``, ``duration_s``, optional ``shape``, ``left_scale``, ``right_scale``); ``cruise``:
:class:`CruisingRider` fields; ``none``."""

SPEED_PERCEPTION_TIME_S = 0.3
"""Time constant of the rider's speed perception, s: a person judges speed over a few hundred
milliseconds (visual flow), far longer than one control step."""

_SINGLE_KEYS = ("peak_torque_nm", "start_s", "duration_s", "shape", "left_scale", "right_scale")


@dataclass(frozen=True)
class SumPush(PushModel):
    """The sum of several push models (e.g. periodic strokes plus one hard push).

    Attributes:
        parts: the models; hand-rim torque = Σ part(t), N·m, + forward.
    """

    parts: tuple[PushModel, ...]

    def reset(self, rng: np.random.Generator) -> None:
        """Reset every part with the env's generator."""
        for p in self.parts:
            p.reset(rng)

    def __call__(self, t: float, measured: Mapping[str, np.ndarray]) -> np.ndarray:
        out = np.zeros(2)
        for p in self.parts:
            out += p(t, measured)
        return out


class CruisingRider(PushModel):
    """Periodic strokes that the rider skips while already going fast enough.

    A scripted :class:`PushStrokes` rider never stops adding energy: with assistance and the
    chair's low rolling drag it speeds up without bound. This rider, like a real one, takes the
    stroke due at ``t_k`` only if the speed it perceives then is below ``target_speed_m_s``.
    Perceived speed: the mean encoder angle's finite difference, low-passed with
    :data:`SPEED_PERCEPTION_TIME_S`, times ``wheel_radius_m``.

    Args:
        target_speed_m_s: cruising speed, m/s, (0, 3]. Default 1.0 m/s: comfortable manual
            wheelchair speed on level ground is 0.9-1.3 m/s (Boninger et al. 2002).
        wheel_radius_m: the wheel radius the rider's sense of speed uses, m. Default 0.305
            (the default 24-inch wheel).
        **strokes: :class:`PushStrokes` fields (cadence, peak torque, start, …).
    """

    def __init__(self, target_speed_m_s: float = 1.0, wheel_radius_m: float = 0.305,
                 **strokes) -> None:
        from wheelchair_env.errors import check_range

        check_range("target_speed_m_s", target_speed_m_s, 0.0, 3.0, "m/s", low_inclusive=False)
        check_range("wheel_radius_m", wheel_radius_m, 0.1, 0.5, "m")
        self.strokes = PushStrokes(**strokes)
        self.target_speed_m_s = float(target_speed_m_s)
        self.wheel_radius_m = float(wheel_radius_m)
        self.reset(None)

    def reset(self, rng) -> None:
        """Forget the perceived speed and the stroke decisions."""
        self._last = None  # (t, mean encoder angle)
        self._speed = 0.0
        self._stroke = -1
        self._take = False

    def __call__(self, t: float, measured: Mapping[str, np.ndarray]) -> np.ndarray:
        enc = measured.get("encoder")
        if enc is not None and np.all(np.isfinite(enc)):
            theta = 0.5 * float(enc[0] + enc[1])
            if self._last is not None and t > self._last[0]:
                dt = t - self._last[0]
                v = (theta - self._last[1]) / dt * self.wheel_radius_m
                a = min(1.0, dt / SPEED_PERCEPTION_TIME_S)
                self._speed += a * (v - self._speed)
            self._last = (t, theta)
        s = self.strokes
        k = int((t - s.start_s - s.phase_s) // s.period_s) if t >= s.start_s + s.phase_s else -1
        if k != self._stroke:
            self._stroke = k
            self._take = self._speed < self.target_speed_m_s
        return s(t, measured) if self._take else np.zeros(2)


def _one(i: int, table: Mapping) -> PushModel:
    from scenarios.scenario import check_keys

    kind = table.get("type")
    fields = {k: v for k, v in table.items() if k != "type"}
    if kind == "none":
        check_keys(f"push[{i}]", fields, ())
        return NoPush()
    if kind == "single":
        check_keys(f"push[{i}]", fields, _SINGLE_KEYS)
        missing = [k for k in _SINGLE_KEYS[:3] if k not in fields]
        if missing:
            raise ConfigError(f"push[{i}].{missing[0]}", None, "required for type 'single'")
        return PushStrokes.single(**fields)
    if kind == "cruise":
        check_keys(f"push[{i}]", fields, (*PushStrokes.__dataclass_fields__,
                                          "target_speed_m_s", "wheel_radius_m"))
        return CruisingRider(**fields)
    if kind == "strokes":
        check_keys(f"push[{i}]", fields, PushStrokes.__dataclass_fields__)
        return PushStrokes(**fields)
    raise ConfigError(f"push[{i}].type", kind, "one of " + ", ".join(PUSH_TYPES))


def build_push(tables: Sequence[Mapping]) -> PushModel:
    """The push model of a scenario's ``[[push]]`` tables (none → :class:`NoPush`)."""
    models = [_one(i, t) for i, t in enumerate(tables)]
    if not models:
        return NoPush()
    return models[0] if len(models) == 1 else SumPush(tuple(models))
