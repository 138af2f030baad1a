"""The documented ``--set`` / ``--grid`` names and how they change a scenario.

Each :class:`Param` has a range (or choices) checked before anything runs: an out-of-range value
raises :class:`~wheelchair_core.errors.ConfigError` naming the parameter and the allowed values.
Besides the names in :data:`PARAMS`, dotted names reach every field directly:
``controller.<param>``, ``terrain.<param>``, ``rider.<field>``, ``chair.<field>``,
``sensors.<field>`` and ``push.<field>`` (the first ``[[push]]`` entry); the parts validate
those when the scenario is built.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from typing import Any

from controllers import PARAMETERS
from scenarios.scenario import Scenario
from wheelchair_core.errors import ConfigError, check_choice, check_range

_ONOFF = {"on": True, "off": False, "true": True, "false": False, "1": True, "0": False}


@dataclass(frozen=True)
class Param:
    """One ``--set`` name.

    Attributes:
        name: the name on the command line.
        doc: meaning, unit and sign.
        kind: ``"float"``, ``"int"``, ``"onoff"`` or ``"choice"``.
        low: smallest value (numbers), inclusive.
        high: largest value (numbers), inclusive.
        choices: allowed values (``"choice"``).
        apply: (scenario, parsed value) → changed scenario.
    """

    name: str
    doc: str
    kind: str
    apply: Callable[[Scenario, Any], Scenario]
    low: float = -math.inf
    high: float = math.inf
    choices: tuple[str, ...] = ()

    def parse(self, text: str) -> Any:
        """Parse and range-check ``text``; raise ConfigError naming the parameter."""
        if self.kind == "onoff":
            v = _ONOFF.get(str(text).lower())
            if v is None:
                raise ConfigError(self.name, text, "on or off")
            return v
        if self.kind == "choice":
            check_choice(self.name, text, self.choices)
            return text
        try:
            v = int(text) if self.kind == "int" else float(text)
        except (TypeError, ValueError):
            what = "an integer" if self.kind == "int" else "a number"
            raise ConfigError(self.name, text, f"{what} from {self.low} to {self.high}") \
                from None
        check_range(self.name, v, self.low, self.high, _unit(self.doc))
        return v

    @property
    def allowed(self) -> str:
        """The allowed values, for ``list``."""
        if self.kind == "onoff":
            return "on|off"
        if self.kind == "choice":
            return "|".join(self.choices)
        return f"[{self.low:g}, {self.high:g}]"


def _unit(doc: str) -> str:
    return doc[doc.index(", ") + 2:].split(",")[0].split(";")[0] if ", " in doc else ""


def _ctrl(key: str, only: tuple[str, ...] = ("paper",), name: str = ""
          ) -> Callable[[Scenario, Any], Scenario]:
    """``--set name=v`` → ``controller_params[key] = v``; errors name ``name`` (the --set
    name as typed; default ``key``)."""
    def apply(s: Scenario, v: Any) -> Scenario:
        if s.controller not in only:
            raise ConfigError(name or key, v, "only with controller "
                              + " or ".join(repr(c) for c in only)
                              + f" (this run uses {s.controller!r})")
        return s.replace(controller_params={**s.controller_params, key: v})
    return apply


def _alpha_max(s: Scenario, v: float) -> Scenario:
    key = {"paper": "alpha_max", "conventional": "alpha"}.get(s.controller)
    if key is None:
        raise ConfigError("alpha_max", v, "only with controller 'paper' or 'conventional' "
                          f"(this run uses {s.controller!r})")
    return s.replace(controller_params={**s.controller_params, key: v})


def _controller(s: Scenario, name: str) -> Scenario:
    """Switch to controller ``name``, keeping the scenario's ``[controller.params]`` that it
    accepts (all of them when the controller does not change) and dropping the rest."""
    if name == s.controller:
        return s
    accepted = PARAMETERS[name]
    return s.replace(controller=name, controller_params={
        k: v for k, v in s.controller_params.items() if k in accepted})


_SLOPE_KEY = {"ramp": "angle_deg", "landing": "angle_deg", "course": "ramp_angle_deg"}


def _terrain(keys: Mapping[str, str], name: str) -> Callable[[Scenario, Any], Scenario]:
    def apply(s: Scenario, v: Any) -> Scenario:
        key = keys.get(s.terrain)
        if key is None:
            raise ConfigError(name, v, "only on terrains " + ", ".join(keys)
                              + f" (this scenario uses {s.terrain!r})")
        drop = {key, key.replace("_deg", "_rad")}  # a degree value replaces a radian one
        params = {k: x for k, x in s.terrain_params.items() if k not in drop}
        return s.replace(terrain_params={**params, key: v})
    return apply


def _field(section: str, key: str) -> Callable[[Scenario, Any], Scenario]:
    def apply(s: Scenario, v: Any) -> Scenario:
        return s.replace(**{section: {**getattr(s, section), key: v}})
    return apply


def _push(key: str, name: str = "") -> Callable[[Scenario, Any], Scenario]:
    """Set ``key`` of the first push that is not ``none`` (errors name ``name`` or
    ``push.<key>``, as typed)."""
    def apply(s: Scenario, v: Any) -> Scenario:
        pushes = [dict(p) for p in s.push]
        i = next((j for j, p in enumerate(pushes) if p["type"] != "none"), None)
        if i is None:
            raise ConfigError(name or f"push.{key}", v, "only in scenarios with a push")
        pushes[i][key] = v
        return s.replace(push=tuple(pushes))
    return apply


PARAMS: tuple[Param, ...] = (
    Param("beta", "β of eq. 9, s; larger cuts assistance earlier near the balance point",
          "float", _ctrl("beta"), 0.0, 100.0),
    Param("alpha_max", "largest assistance ratio (controller conventional: its constant α), "
          "dimensionless", "float", _alpha_max, 0.0, 10.0),
    Param("bd", "Bd, gravity compensator damping, N·m·s/rad", "float",
          _ctrl("damping_nms", name="bd"), 0.0, 1000.0),
    Param("jd", "Jd, gravity compensator inertia, kg·m²", "float",
          _ctrl("inertia_kgm2", name="jd"), 0.0, 100.0),
    Param("kd", "Kd, optional holding stiffness, N·m/rad (0 = off, as in the paper)", "float",
          _ctrl("stiffness_nm_rad", name="kd"), 0.0, 1000.0),
    Param("derivative_filter", "τ of the gravity compensator's Jd·s/(τs + 1), s "
          "(0 = the paper's unfiltered Jd·s)", "float",
          _ctrl("derivative_filter_s", name="derivative_filter"), 0.0, 1.0),
    Param("gravity", "gravity compensation (SPEC §5)", "onoff", _ctrl("gravity")),
    Param("lateral", "lateral (cross-slope) compensation (SPEC §6)", "onoff", _ctrl("lateral")),
    Param("lateral_stiffness", "KdΔ, lateral compensator stiffness on the wheel-angle "
          "half-difference, N·m/rad", "float",
          _ctrl("lateral_stiffness_nm_rad", name="lateral_stiffness"), 0.0, 1e4),
    Param("lateral_damping", "BdΔ, lateral compensator damping on the wheel-speed "
          "half-difference, N·m·s/rad", "float",
          _ctrl("lateral_damping_nms", name="lateral_damping"), 0.0, 1e4),
    Param("law", "assistance-ratio law of controller paper", "choice", _ctrl("law"),
          choices=("phase_plane", "constant")),
    Param("encoder_form", "observer's encoder model (relative = physical, paper = eq. 5)",
          "choice", _ctrl("encoder_form"), choices=("relative", "paper")),
    Param("rise_time_constant_s", "eq. 8 lag while the push rises, s", "float",
          _ctrl("rise_time_constant_s", ("paper", "conventional")), 0.001, 10.0),
    Param("fall_time_constant_s", "eq. 8 lag while the push fades, s", "float",
          _ctrl("fall_time_constant_s", ("paper", "conventional")), 0.001, 10.0),
    Param("slope_deg", "ramp angle, deg, + uphill (ramp, landing, course)", "float",
          _terrain(_SLOPE_KEY, "slope_deg"), -10.0, 10.0),
    Param("cross_slope_deg", "cross slope, deg, + right side lower (cross_slope, course)",
          "float", _terrain({"cross_slope": "angle_deg", "course": "cross_angle_deg"},
                            "cross_slope_deg"), -6.0, 6.0),
    Param("step_height_m", "step height, m, + up (step, course)", "float",
          _terrain({"step": "height_m", "course": "step_height_m"}, "step_height_m"),
          -0.10, 0.10),
    Param("friction", "ground friction coefficient, dimensionless", "float",
          lambda s, v: s.replace(terrain_params={**s.terrain_params, "friction": v}), 0.1, 2.0),
    Param("rider_mass_kg", "rider mass, kg", "float", _field("rider", "mass_kg"), 30.0, 150.0),
    Param("peak_motor_torque_nm", "hub-motor limit per wheel, N·m", "float",
          _field("chair", "peak_motor_torque_nm"), 1.0, 150.0),
    Param("anti_tip", "rear anti-tip bars", "onoff", _field("chair", "anti_tip")),
    Param("push_peak_nm", "peak hand-rim torque of the (first) push, N·m per wheel, + forward",
          "float", _push("peak_torque_nm", "push_peak_nm"), 0.0, 200.0),
    Param("push_start_s", "start of the (first) push, s", "float",
          _push("start_s", "push_start_s"), 0.0, 60.0),
    Param("sensors", "sensor realism: default (noise, bias, quantisation) or ideal", "choice",
          lambda s, v: s.replace(sensors=v), choices=("default", "ideal")),
    Param("controller", "controller: none, conventional (eq. 8, constant α) or paper; keeps "
          "the scenario's [controller.params] it accepts", "choice", _controller,
          choices=("none", "conventional", "paper")),
    Param("duration_s", "simulated time, s", "float",
          lambda s, v: s.replace(duration_s=v), 0.01, 60.0),
    Param("seed", "env seed (sensor noise), integer", "int",
          lambda s, v: s.replace(seed=v), 0, 2**32 - 1),
)
BY_NAME: Mapping[str, Param] = {p.name: p for p in PARAMS}
_SECTIONS = {"controller": "controller_params", "terrain": "terrain_params", "rider": "rider",
             "chair": "chair", "sensors": "sensor_params"}


def _literal(text: str) -> Any:
    low = text.lower()
    if low in ("true", "on"):
        return True
    if low in ("false", "off"):
        return False
    for cast in (int, float):
        try:
            return cast(text)
        except ValueError:
            pass
    return text


def parse_value(key: str, text: str) -> Any:
    """The value ``key=text`` sets: a documented name's parsed, range-checked value (ConfigError
    otherwise), or for a dotted name the TOML-like literal (bool, int, float or the text)."""
    return BY_NAME[key].parse(text) if key in BY_NAME else _literal(text)


def parse_assignment(text: str) -> tuple[str, str]:
    """Split ``"key=value"``; raise ConfigError when there is no ``=``."""
    key, sep, value = text.partition("=")
    if not sep or not key.strip():
        raise ConfigError("--set", text, "key=value, e.g. beta=3")
    return key.strip(), value.strip()


def apply_param(s: Scenario, key: str, text: str) -> tuple[Scenario, Any]:
    """Apply one ``key=value``; return the new scenario and the parsed value.

    Raises:
        ConfigError: unknown name (listing the documented ones) or a bad value.
    """
    if key in BY_NAME:
        v = BY_NAME[key].parse(text)
        return BY_NAME[key].apply(s, v), v
    section, dot, field = key.partition(".")
    if dot and field and (section in _SECTIONS or section == "push"):
        v = _literal(text)
        if section == "push":
            return _push(field)(s, v), v
        attr = _SECTIONS[section]
        return s.replace(**{attr: {**getattr(s, attr), field: v}}), v
    raise ConfigError("--set " + key, text, "one of " + ", ".join(BY_NAME)
                      + ", or controller.*, terrain.*, rider.*, chair.*, sensors.*, push.*")


def apply_params(s: Scenario, assignments: Iterable[tuple[str, str]]) -> tuple[Scenario, dict]:
    """Apply ``(key, text)`` pairs in order (``controller`` first, so its params survive),
    then validate the result by building every part.

    Returns:
        The scenario and the parsed values, key → value.
    """
    items = sorted(assignments, key=lambda kv: kv[0] != "controller")
    values: dict[str, Any] = {}
    for key, text in items:
        s, values[key] = apply_param(s, key, text)
    s.validate()
    return s, values
