"""The camera interface the pick-and-place loop knows: ``Camera.capture() -> Frame``.

``inference.sim.cell.SimCamera`` renders the MuJoCo cell (the default); a RealSense D435 driver can implement
the same protocol without touching the loop.

Frame conventions (the same as ``meta.json`` of ``sim_datagen``):
  - ``K``: 3x3 pinhole intrinsics of the colour stream, pixels;
  - ``T_world_cam``: 4x4 camera-to-world, OpenCV camera axes (x right, y down, z forward);
  - ``depth_m``: metric depth along the optical axis (z_cam), aligned to the colour image, NaN = invalid.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np


@dataclass
class Frame:
    """One capture: colour + aligned depth, intrinsics, camera pose, capture time."""

    rgb: np.ndarray  # (H, W, 3) uint8
    depth_m: np.ndarray  # (H, W) float32 metres, NaN = invalid
    K: np.ndarray  # (3, 3)
    T_world_cam: np.ndarray  # (4, 4) camera -> world, OpenCV axes
    stamp_s: float = 0.0  # capture time (simulated seconds for the sim camera)
    meta: dict = field(default_factory=dict)  # optional extras (e.g. the sim's instance map for debugging)

    @property
    def shape(self) -> tuple[int, int]:
        return int(self.rgb.shape[0]), int(self.rgb.shape[1])

    def check(self) -> None:
        """Raise ValueError naming the field when the frame is malformed."""
        if self.rgb.ndim != 3 or self.rgb.shape[2] != 3 or self.rgb.dtype != np.uint8:
            raise ValueError(f"Frame.rgb: expected (H, W, 3) uint8, got {self.rgb.shape} {self.rgb.dtype}")
        if self.depth_m.shape != self.rgb.shape[:2]:
            raise ValueError(f"Frame.depth_m: shape {self.depth_m.shape} != rgb {self.rgb.shape[:2]}")
        if np.asarray(self.K).shape != (3, 3):
            raise ValueError(f"Frame.K: expected (3, 3), got {np.asarray(self.K).shape}")
        if np.asarray(self.T_world_cam).shape != (4, 4):
            raise ValueError(f"Frame.T_world_cam: expected (4, 4), got {np.asarray(self.T_world_cam).shape}")


@runtime_checkable
class Camera(Protocol):
    """A fixed (eye-to-hand) RGB-D camera."""

    def capture(self) -> Frame: ...


__all__ = ["Camera", "Frame"]
