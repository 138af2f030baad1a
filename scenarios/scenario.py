"""A scenario is data: terrain, rider, chair, sensors + faults, push script, controller, duration.

Scenarios are frozen dataclasses, loaded from TOML files (the built-ins live in
``scenarios/builtin/*.toml``; users add their own files without touching code). Every key is
checked: an unknown key raises :class:`~wheelchair_core.errors.ConfigError` naming the key and
listing the allowed ones. :meth:`Scenario.validate` builds every part (terrain, rider, sensors,
push, controller) so that a bad value fails before anything runs or is written.

TOML layout (every table optional except ``name``)::

    name = "hill-climb"
    description = "..."
    duration_s = 10.0            # simulated time, s
    seed = 0                     # env seed (sensor noise)
    metrics = ["distance_m", "rollback_m"]   # shown in summaries; metrics.json has all
    climb_distance_m = 3.0       # climb_time_s = time to travel this far, m (optional)

    [terrain]                    # a wheelchair_env.terrain preset and its parameters
    preset = "ramp"
    angle_deg = 4.76

    [rider]                      # RiderConfig fields, e.g. mass_kg
    [chair]                      # ChairConfig fields except rider, e.g. peak_motor_torque_nm
    [sensors]                    # preset = "default" | "ideal", plus SensorConfig fields
    [[sensors.faults]]           # type = noise_burst | bias_step | stuck | dropout + fields
    [[push]]                     # type = strokes | single | none + fields; entries are summed
    [controller]                 # name = none | conventional | paper
    [controller.params]          # that controller's parameters
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from controllers import CONTROLLERS, make_controller
from scenarios.metrics import METRIC_NAMES
from scenarios.push_script import PUSH_TYPES, build_push
from wheelchair_core.errors import ConfigError, check_choice, check_number, check_range
from wheelchair_env.chair_config import ChairConfig, RiderConfig
from wheelchair_env.faults import BiasStep, Dropout, NoiseBurst, Stuck
from wheelchair_env.sensors import SensorConfig
from wheelchair_env.terrain import PRESETS, make_terrain

MAX_DURATION_S = 60.0
"""Longest scenario, s: three times the paper's longest runs (10-20 s, SPEC §7)."""

FAULT_TYPES: Mapping[str, type] = {"noise_burst": NoiseBurst, "bias_step": BiasStep,
                                   "stuck": Stuck, "dropout": Dropout}
SENSOR_PRESETS: tuple[str, ...] = ("default", "ideal")

_TOP_KEYS = ("name", "description", "duration_s", "seed", "metrics", "climb_distance_m",
             "terrain", "rider", "chair", "sensors", "push", "controller")
_CHAIR_KEYS = tuple(f for f in ChairConfig.__dataclass_fields__ if f != "rider")
_RIDER_KEYS = tuple(RiderConfig.__dataclass_fields__)
_SENSOR_KEYS = tuple(f for f in SensorConfig.__dataclass_fields__ if f != "faults")


def check_keys(section: str, table: Mapping[str, Any], allowed) -> None:
    """Raise ConfigError naming the first key of ``table`` not in ``allowed``."""
    unknown = sorted(set(table) - set(allowed))
    if unknown:
        raise ConfigError(f"{section}.{unknown[0]}" if section else unknown[0],
                          table[unknown[0]], "keys " + ", ".join(sorted(allowed)))


def _table(section: str, value: Any) -> dict:
    if not isinstance(value, Mapping):
        raise ConfigError(section, value, "a table (key = value pairs)")
    return dict(value)


@dataclass(frozen=True)
class Scenario:
    """One reproducible run, all SI units.

    Attributes:
        name: scenario name, e.g. ``"tip-over"``.
        description: one line for ``list``.
        terrain: a :data:`wheelchair_env.terrain.PRESETS` name.
        terrain_params: that preset's parameters (e.g. ``{"angle_deg": 4.76}``, + uphill).
        rider: :class:`RiderConfig` fields (e.g. ``{"mass_kg": 75.0}``).
        chair: :class:`ChairConfig` fields other than ``rider``.
        sensors: ``"default"`` (realistic noise) or ``"ideal"``.
        sensor_params: :class:`SensorConfig` field overrides.
        faults: fault tables, each ``{"type": "noise_burst"|..., **fields}``.
        push: push tables, each ``{"type": "strokes"|"single"|"none", **fields}``; their
            torques (N·m, + forward) are summed.
        controller: ``"none"``, ``"conventional"`` or ``"paper"``.
        controller_params: keyword arguments of ``controllers.make_controller``.
        duration_s: simulated time, s, (0, 60]. The run stops earlier if the chair tips.
        seed: env seed (sensor noise, initial gyro bias), integer ≥ 0.
        metrics: names shown in summaries and sweep tables (``metrics.json`` has all).
        climb_distance_m: distance along the path that defines ``climb_time_s``, m; None when
            the scenario is not a climb.
    """

    name: str
    description: str = ""
    terrain: str = "flat"
    terrain_params: dict = field(default_factory=dict)
    rider: dict = field(default_factory=dict)
    chair: dict = field(default_factory=dict)
    sensors: str = "default"
    sensor_params: dict = field(default_factory=dict)
    faults: tuple = ()
    push: tuple = ()
    controller: str = "paper"
    controller_params: dict = field(default_factory=dict)
    duration_s: float = 10.0
    seed: int = 0
    metrics: tuple = METRIC_NAMES
    climb_distance_m: float | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ConfigError("name", self.name, "a non-empty string")
        check_choice("terrain.preset", self.terrain, PRESETS)
        check_choice("sensors.preset", self.sensors, SENSOR_PRESETS)
        check_choice("controller.name", self.controller, tuple(CONTROLLERS))
        if not isinstance(self.description, str):
            raise ConfigError("description", self.description, "a string")
        # Numbers by type (a string or bool is refused, not converted), then range.
        duration = check_number("duration_s", self.duration_s, 0.0, MAX_DURATION_S, "s")
        check_range("duration_s", duration, 0.0, MAX_DURATION_S, "s", low_inclusive=False)
        object.__setattr__(self, "duration_s", duration)
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ConfigError("seed", self.seed, "an integer ≥ 0")
        object.__setattr__(self, "faults", tuple(self.faults))
        object.__setattr__(self, "push", tuple(self.push))
        if isinstance(self.metrics, str) or not isinstance(self.metrics, (list, tuple)):
            raise ConfigError("metrics", self.metrics, "a list of metric names, e.g. "
                              '["distance_m", "rollback_m"], from: ' + ", ".join(METRIC_NAMES))
        object.__setattr__(self, "metrics", tuple(self.metrics))
        for i, m in enumerate(self.metrics):
            check_choice(f"metrics[{i}]", m, METRIC_NAMES)
        if self.climb_distance_m is not None:
            climb = check_number("climb_distance_m", self.climb_distance_m, 0.0, 100.0, "m")
            check_range("climb_distance_m", climb, 0.0, 100.0, "m", low_inclusive=False)
            object.__setattr__(self, "climb_distance_m", climb)
        check_keys("rider", self.rider, _RIDER_KEYS)
        check_keys("chair", self.chair, _CHAIR_KEYS)
        check_keys("sensors", self.sensor_params, _SENSOR_KEYS)
        for i, f in enumerate(self.faults):
            _table(f"sensors.faults[{i}]", f)
            check_choice(f"sensors.faults[{i}].type", f.get("type"), tuple(FAULT_TYPES))
        for i, p in enumerate(self.push):
            _table(f"push[{i}]", p)
            check_choice(f"push[{i}].type", p.get("type"), PUSH_TYPES)

    # --- building the parts -----------------------------------------------------------------

    def chair_config(self) -> ChairConfig:
        """The :class:`ChairConfig` with the rider."""
        return ChairConfig(rider=RiderConfig(**self.rider), **self.chair)

    def sensor_config(self) -> SensorConfig:
        """The :class:`SensorConfig`: preset, overrides, faults."""
        faults = []
        for i, f in enumerate(self.faults):
            cls = FAULT_TYPES[f["type"]]
            fields = {k: v for k, v in f.items() if k != "type"}
            check_keys(f"sensors.faults[{i}]", fields, cls.__dataclass_fields__)
            if "end_s" in fields and fields["end_s"] is None:
                fields["end_s"] = math.inf
            faults.append(cls(**fields))
        base = SensorConfig.ideal() if self.sensors == "ideal" else SensorConfig()
        return dataclasses.replace(base, **self.sensor_params, faults=tuple(faults))

    def env_kwargs(self) -> dict[str, Any]:
        """Keyword arguments of ``wheelchair_env.env.WheelchairEnv``."""
        return {"terrain": make_terrain(self.terrain, **self.terrain_params),
                "chair": self.chair_config(), "sensors": self.sensor_config(),
                "push": build_push(self.push)}

    def make_controller(self, chair=None, dt: float | None = None):
        """The controller (reset for ``chair`` at ``dt`` s when both are given)."""
        return make_controller(self.controller, chair, dt, **self.controller_params)

    def validate(self) -> None:
        """Build every part once; raise ConfigError (field, value, allowed) on a bad value."""
        self.env_kwargs()
        self.make_controller()

    def replace(self, **changes: Any) -> Scenario:
        """A copy with ``changes`` (validated again by ``__post_init__``)."""
        return dataclasses.replace(self, **changes)


def scenario_from_dict(data: Mapping[str, Any], source: str = "") -> Scenario:
    """Build a :class:`Scenario` from the TOML layout of the module docstring.

    Raises:
        ConfigError: unknown key (naming it and the allowed keys) or a bad value.
    """
    check_keys("", data, _TOP_KEYS)
    if "name" not in data:
        raise ConfigError("name", None, f"a scenario name (missing in {source or 'the file'})")
    kw: dict[str, Any] = {k: data[k] for k in ("name", "description", "duration_s", "seed",
                                               "climb_distance_m") if k in data}
    if "metrics" in data:
        kw["metrics"] = data["metrics"]  # checked (a list of names) by Scenario
    terrain = _table("terrain", data.get("terrain", {}))
    kw["terrain"] = terrain.pop("preset", "flat")
    kw["terrain_params"] = terrain
    kw["rider"] = _table("rider", data.get("rider", {}))
    kw["chair"] = _table("chair", data.get("chair", {}))
    sensors = _table("sensors", data.get("sensors", {}))
    kw["sensors"] = sensors.pop("preset", "default")
    kw["faults"] = tuple(_table("sensors.faults", f) for f in sensors.pop("faults", []))
    kw["sensor_params"] = sensors
    push = data.get("push", [])
    kw["push"] = tuple(_table("push", p) for p in (push if isinstance(push, list) else [push]))
    ctrl = _table("controller", data.get("controller", {}))
    check_keys("controller", ctrl, ("name", "params"))
    kw["controller"] = ctrl.get("name", "paper")
    kw["controller_params"] = _table("controller.params", ctrl.get("params", {}))
    return Scenario(**kw)


def load_scenario_file(path: str | Path) -> Scenario:
    """Load and validate a scenario TOML file."""
    p = Path(path)
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(str(p), "invalid TOML", str(e)) from None
    scn = scenario_from_dict(data, str(p))
    scn.validate()
    return scn
