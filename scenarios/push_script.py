"""Push scripts of scenarios: tables → one picklable push model (sum of the entries)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from wheelchair_core.errors import ConfigError
from wheelchair_env.push import CruisingRider, NoPush, PushModel, PushStrokes

PUSH_TYPES: tuple[str, ...] = ("strokes", "single", "cruise", "none")
"""``strokes``: :class:`PushStrokes` fields; ``single``: one stroke (``peak_torque_nm``,
``start_s``, ``duration_s``, optional ``shape``, ``left_scale``, ``right_scale``); ``cruise``:
:class:`~wheelchair_env.push.CruisingRider` fields; ``none``."""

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
