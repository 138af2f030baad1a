"""Test configuration: headless rendering by default (CI has no display)."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")
