"""What each package loads: the controllers never need the simulator."""

from __future__ import annotations

import subprocess
import sys


def _modules_after(statement: str) -> set[str]:
    """Top-level modules loaded by ``statement`` in a fresh interpreter."""
    code = f"import sys; {statement}; print(' '.join(sorted(sys.modules)))"
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True,
                         text=True).stdout
    return {name.split(".")[0] for name in out.split()}


def test_import_controllers_loads_neither_gymnasium_nor_mujoco():
    """Asserts that ``import controllers`` in a fresh interpreter imports neither gymnasium,
    mujoco nor the env package (controllers see measurements and a chair summary only)."""
    loaded = _modules_after("import controllers")
    assert not loaded & {"gymnasium", "mujoco", "wheelchair_env"}, loaded & {
        "gymnasium", "mujoco", "wheelchair_env"}


def test_the_core_package_is_pure():
    """Asserts that ``wheelchair_core`` (errors, chair summary, phase plane) loads neither
    gymnasium, mujoco nor scipy."""
    loaded = _modules_after("import wheelchair_core.errors, wheelchair_core.chair_summary, "
                            "wheelchair_core.phase_plane")
    assert not loaded & {"gymnasium", "mujoco", "scipy", "wheelchair_env"}
