"""Offscreen (``rgb_array``) and on-screen (``human``) rendering; light settings for CPU speed."""

from __future__ import annotations

import os
from typing import Any

import mujoco
import numpy as np

from wheelchair_env import names


def make_renderer(model: mujoco.MjModel, width: int, height: int) -> mujoco.Renderer:
    """An offscreen renderer with shadows and reflections off (fast on CPU, e.g. EGL/OSMesa)."""
    model.vis.global_.offwidth = max(model.vis.global_.offwidth, width)
    model.vis.global_.offheight = max(model.vis.global_.offheight, height)
    renderer = mujoco.Renderer(model, height=height, width=width)
    renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
    renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = 0
    return renderer


def render_frame(renderer: mujoco.Renderer, data: mujoco.MjData) -> np.ndarray:
    """RGB image (height, width, 3) uint8 from the tracking camera."""
    renderer.update_scene(data, camera=names.TRACKING_CAMERA)
    return renderer.render()


def sync_viewer(viewer: Any, model: mujoco.MjModel, data: mujoco.MjData) -> Any:
    """Open (first call) or refresh the passive MuJoCo viewer; needs a display."""
    if viewer is None:
        if not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY"):
            raise RuntimeError("render_mode='human' needs a display; use 'rgb_array' headless")
        import mujoco.viewer

        viewer = mujoco.viewer.launch_passive(model, data)
    viewer.sync()
    return viewer
