"""The built-in scenarios (``scenarios/builtin/*.toml``) and loading by name or path."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from scenarios.scenario import Scenario, load_scenario_file
from wheelchair_core.errors import ConfigError


def _builtin_dir() -> Path:
    return Path(str(resources.files("scenarios") / "builtin"))


def builtin_names() -> tuple[str, ...]:
    """Names of the built-in scenarios, sorted."""
    return tuple(sorted(p.stem for p in _builtin_dir().glob("*.toml")))


def load(name_or_path: str) -> Scenario:
    """A built-in scenario by name, or a user's scenario from a ``.toml`` path.

    Raises:
        ConfigError: unknown scenario (listing the built-ins) or a bad file.
    """
    if name_or_path in builtin_names():
        return load_scenario_file(_builtin_dir() / f"{name_or_path}.toml")
    p = Path(name_or_path)
    if p.suffix == ".toml" and p.is_file():
        return load_scenario_file(p)
    raise ConfigError("scenario", name_or_path,
                      "one of " + ", ".join(builtin_names()) + ", or a path to a .toml file")
