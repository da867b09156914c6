"""A grasp candidate from the depth when the grasp net's candidates on a target all fail (ours, not in the paper).

The learned mask can miss part of a box's top (a plain white face the segmenter leaves out, seen in the
cell's learned episodes): the grasp net, shown only the masked part, then closes along the wrong side and
every candidate spans more than the stroke. Here the target's top is grown from its mask over the depth
pixels at the same height (``top_region``), and one candidate closes across the short side of that region's
minimum-area rectangle at its centre (``across_the_top``). ``Pipeline.choose_target`` tries it last, through
the same 3-D pose and checks as the net's candidates (``pipeline.grasp.top_fallback``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from .grasp_pose import Grasp2D


def world_heights(depth_m: np.ndarray, K, T_world_cam) -> np.ndarray:
    """(H, W) world z of every pixel (NaN where the depth is not valid)."""
    h, w = depth_m.shape
    z = np.asarray(depth_m, np.float64)
    z = np.where(np.isfinite(z) & (z > 0), z, np.nan)
    uu, vv = np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64))
    T = np.asarray(T_world_cam, np.float64)
    row = T[2, :3] @ np.linalg.inv(np.asarray(K, np.float64))  # world z per unit camera depth, as a row
    return (row[0] * uu + row[1] * vv + row[2]) * z + T[2, 3]


def top_region(mask: np.ndarray, depth_m: np.ndarray, K, T_world_cam, tolerance_m: float = 0.004,
               reach_px: int = 80) -> tuple[np.ndarray, float] | None:
    """The target's top seen in the depth: the pixels within ``reach_px`` of ``mask`` whose world z is within
    ``tolerance_m`` of the mask's top height (the 90th percentile of its heights), connected to the mask's own
    pixels at that height. Returns (region mask, top z) or None when the mask has no valid depth."""
    ys, xs = np.nonzero(mask)
    if not len(ys):
        return None
    h, w = mask.shape
    y0, y1 = max(ys.min() - reach_px, 0), min(ys.max() + reach_px + 1, h)
    x0, x1 = max(xs.min() - reach_px, 0), min(xs.max() + reach_px + 1, w)
    z = world_heights(depth_m[y0:y1, x0:x1], _shifted_K(K, x0, y0), T_world_cam)
    m = mask[y0:y1, x0:x1]
    zm = z[m & np.isfinite(z)]
    if zm.size < 5:
        return None
    top = float(np.percentile(zm, 90))
    level = (np.abs(np.nan_to_num(z, nan=-1e9) - top) <= tolerance_m).astype(np.uint8)
    _, labels = cv2.connectedComponents(level, connectivity=8)
    seeds = np.unique(labels[(level > 0) & m])
    region = np.isin(labels, seeds[seeds > 0])
    out = np.zeros_like(mask, dtype=bool)
    out[y0:y1, x0:x1] = region
    return out, top


def _shifted_K(K, x0: int, y0: int) -> np.ndarray:
    """The intrinsics of the image crop starting at pixel (x0, y0)."""
    K = np.asarray(K, np.float64).copy()
    K[0, 2] -= x0
    K[1, 2] -= y0
    return K


def across_the_top(mask: np.ndarray, depth_m: np.ndarray, K, T_world_cam, tolerance_m: float = 0.004
                   ) -> tuple[Grasp2D, np.ndarray] | None:
    """One grasp closing across the short side of the target's top (``top_region``) at its centre, and the
    region (the mask the 3-D pose centres on). None when there is no top to see."""
    found = top_region(mask, depth_m, K, T_world_cam, tolerance_m)
    if found is None:
        return None
    region, _ = found
    pts = np.argwhere(region)[:, ::-1].astype(np.float32)  # (x, y)
    if len(pts) < 5:
        return None
    corners = cv2.boxPoints(cv2.minAreaRect(pts))
    e1, e2 = corners[1] - corners[0], corners[2] - corners[1]
    short = e1 if np.linalg.norm(e1) <= np.linalg.norm(e2) else e2
    centre = corners.mean(axis=0)
    angle = math.atan2(float(short[1]), float(short[0])) % math.pi
    return Grasp2D((float(centre[0]), float(centre[1])), angle, float(np.linalg.norm(short)), 0.0), region


@dataclass
class TopFallback:
    """``pipeline.grasp.top_fallback`` / ``top_fallback_tolerance_m``: when ``across_the_top`` is tried after the
    net's candidates on a target: never (off), when every one closed along the drug's length (span), or after
    any failure (any)."""

    mode: str = "off"
    tolerance_m: float = 0.004

    @classmethod
    def from_config(cls, grasp_cfg) -> TopFallback:
        from datasets.errors import ConfigError

        mode = grasp_cfg.get("top_fallback", "off")
        mode = "off" if mode is False else str(mode)  # YAML reads a bare off as false
        if mode not in ("off", "span", "any"):
            raise ConfigError(f"pipeline.grasp.top_fallback: {mode!r}; use off, span or any")
        return cls(mode, float(grasp_cfg.get("top_fallback_tolerance_m", 0.004)))

    def candidate(self, mask, frame, tried: int, spans_only: bool) -> tuple[Grasp2D, np.ndarray] | None:
        """The depth's candidate after ``tried`` net candidates failed (``spans_only``: all along the length)."""
        if self.mode == "off" or (self.mode == "span" and not (tried and spans_only)):
            return None
        return across_the_top(mask, frame.depth_m, frame.K, frame.T_world_cam, self.tolerance_m)
