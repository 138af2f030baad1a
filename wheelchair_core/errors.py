"""Domain exceptions of the testbed. Pure Python: controllers may import this module."""

from __future__ import annotations

import numbers
from typing import Any


class ConfigError(ValueError):
    """A configuration field is out of its allowed range.

    The message always names the field, the value and what is allowed, e.g.
    ``rider.mass_kg = -3.0 is out of range; allowed: 30 to 200 kg``.
    """

    def __init__(self, field: str, value: Any, allowed: str) -> None:
        self.field = field
        self.value = value
        self.allowed = allowed
        super().__init__(f"{field} = {value!r} is out of range; allowed: {allowed}")


def check_range(
    field: str,
    value: float,
    low: float,
    high: float,
    unit: str = "",
    *,
    low_inclusive: bool = True,
    high_inclusive: bool = True,
) -> None:
    """Raise :class:`ConfigError` unless ``low <= value <= high`` (bounds inclusive by default).

    NaN is always rejected. ``unit`` is only used in the message.
    """
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ConfigError(field, value, f"a number from {low} to {high} {unit}".strip()) from None
    ok_low = v >= low if low_inclusive else v > low
    ok_high = v <= high if high_inclusive else v < high
    if not (ok_low and ok_high):  # also catches NaN
        lo = "[" if low_inclusive else "("
        hi = "]" if high_inclusive else ")"
        raise ConfigError(field, value, f"{lo}{low}, {high}{hi} {unit}".strip())


def check_number(field: str, value: Any, low: float, high: float, unit: str = "") -> float:
    """``value`` as a float if it is a real number (not a bool, not a string) in
    [low, high]; else :class:`ConfigError` naming the field and the range."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ConfigError(field, value, f"a number from {low} to {high} {unit}".strip())
    check_range(field, value, low, high, unit)
    return float(value)


def check_int(field: str, value: Any, low: int, high: int) -> int:
    """``value`` if it is an integer (not a bool) in [low, high]; else :class:`ConfigError`
    saying "an integer from low to high"."""
    if (isinstance(value, bool) or not isinstance(value, numbers.Integral)
            or not low <= value <= high):
        raise ConfigError(field, value, f"an integer from {low} to {high}")
    return int(value)


def check_choice(field: str, value: Any, choices: tuple[str, ...] | list[str]) -> None:
    """Raise :class:`ConfigError` unless ``value`` is one of ``choices``."""
    if value not in choices:
        raise ConfigError(field, value, "one of " + ", ".join(repr(c) for c in choices))
