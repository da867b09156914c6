"""Pictures of a physical grasp trial: a PNG strip of the key moments (start, at the grasp, closed, lifted,
end), each rendered from an oblique camera aimed at the grasp, with the outcome written on it."""

from __future__ import annotations

import os
from pathlib import Path

import cv2
import numpy as np

from sim_datagen import gl  # noqa: F401

import mujoco  # noqa: E402  isort: skip


def render_strip(frames: list, out: str | Path, result=None, size: tuple[int, int] = (320, 240)) -> Path:
    """``frames``: [(label, model, data)] from ``run_trial(frames=...)``; writes ``out`` (PNG, temp + rename)."""
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    if not frames:
        raise ValueError("no frames to draw: the trial stopped before the gripper was placed")
    w, h = size
    model = frames[0][1]
    look_at = np.zeros(3)
    if result is not None and result.grasp3d is not None:
        look_at = np.asarray(result.grasp3d.position_world, float)
    tiles = []
    renderer = mujoco.Renderer(model, height=h, width=w)
    try:
        cam = mujoco.MjvCamera()
        cam.type = mujoco.mjtCamera.mjCAMERA_FREE
        cam.lookat[:] = look_at + np.array([0.0, 0.0, 0.04])
        cam.distance, cam.azimuth, cam.elevation = 0.55, 135.0, -40.0
        for label, _, data in frames:
            renderer.update_scene(data, camera=cam)
            img = np.ascontiguousarray(renderer.render()[:, :, ::-1])
            cv2.putText(img, label, (6, 18), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (255, 255, 255), 1, cv2.LINE_AA)
            tiles.append(img)
    finally:
        renderer.close()
    strip = np.concatenate(tiles, axis=1)
    if result is not None:
        text = "success" if result.success else f"FAIL: {result.reason}"[:90]
        bar = np.full((24, strip.shape[1], 3), 30, np.uint8)
        cv2.putText(bar, text, (6, 17), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (255, 255, 255), 1, cv2.LINE_AA)
        strip = np.concatenate([bar, strip], axis=0)
    tmp = out.with_name(f".{out.stem}.{os.getpid()}.tmp.png")
    cv2.imwrite(str(tmp), strip)
    os.replace(tmp, out)
    return out
