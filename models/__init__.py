"""MJCF models of the testbed: a data package, found from a source checkout and from a wheel."""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path

__all__ = ["WHEELCHAIR_DIR", "scene_path", "wheelchair_path"]

WHEELCHAIR_DIR: Path = Path(str(files(__name__).joinpath("wheelchair")))
"""Folder of the chair + rider model (Menagerie layout)."""


def wheelchair_path() -> Path:
    """Path of the chair + rider MJCF file."""
    return WHEELCHAIR_DIR / "wheelchair.xml"


def scene_path() -> Path:
    """Path of the stand-alone scene (chair on level ground)."""
    return WHEELCHAIR_DIR / "scene.xml"
