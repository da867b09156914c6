"""Grasp labels and the per-pixel target maps the grasp networks learn (pure numpy + OpenCV).

A ``GraspLabel`` is one ground-truth grasp rectangle in image pixels: centre, jaw-closing angle (the meta.json
convention of ``sim_datagen.grasps.image_grasps``: atan2 of the closing direction in image coordinates, v down,
taken modulo pi), length = opening ``width`` along the closing line, height = ``jaw`` (finger pad size), and the
grasp ``mode`` (symmetric | unconstrained | one_way).

AGA maps (AFFGA-Net's adaptive grasping attribute model, REFERENCE.md "AFFGA-Net", Labels):

- confidence: 1 on a band along the jaw-closing line around each positive centre, ``band_length`` x width long and
  ``band_thickness`` x jaw thick, 0 elsewhere;
- angle: 120 bins over [0, 2 pi) (3 deg each); one-way -> the bin of theta, symmetric -> theta and theta + pi,
  unconstrained -> all 120. Stored compactly per pixel as an ``angle code`` (-1 none, 0..119 the bin of theta for
  one-way, 1000 + bin of (theta mod pi) for symmetric, UNCONSTRAINED for all); ``angle_bins`` expands it;
- width: opening / ``width_scale`` (200 px) on the band.

Where two bands overlap the later grasp in the list owns the pixel (bands of one object share its angle).

GR-ConvNet maps (REFERENCE.md "GR-ConvNet / GG-CNN"): Q = 1, cos 2 theta, sin 2 theta and width / 150 (clipped)
on the middle third of each rectangle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

N_ANGLE_BINS = 120
SYMMETRIC_BASE = 1000
UNCONSTRAINED = 2000
MODES = ("one_way", "symmetric", "unconstrained")


@dataclass
class GraspLabel:
    cx: float
    cy: float
    angle: float  # jaw-closing direction, radians (symmetric: in [0, pi))
    width: float  # opening along the closing line, px
    jaw: float  # finger pad extent across it, px
    mode: str = "symmetric"

    def corners(self, height: float | None = None) -> np.ndarray:
        """(4, 2) float corners of the rectangle (length = width along the angle, ``height`` or jaw across)."""
        return rect_corners(self.cx, self.cy, self.angle, self.width, self.jaw if height is None else height)

    def as_row(self) -> list[float]:
        return [self.cx, self.cy, self.angle, self.width, self.jaw, float(MODES.index(self.mode))]

    @classmethod
    def from_row(cls, row) -> GraspLabel:
        return cls(*(float(v) for v in row[:5]), mode=MODES[int(row[5])])


def rect_corners(cx: float, cy: float, angle: float, length: float, height: float) -> np.ndarray:
    d = np.array([math.cos(angle), math.sin(angle)])
    n = np.array([-d[1], d[0]])
    c = np.array([cx, cy])
    return np.stack(
        [c + s1 * d * length / 2 + s2 * n * height / 2 for s1, s2 in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
    )


def angle_bin(theta: float, n_bins: int = N_ANGLE_BINS) -> int:
    """Bin of an angle in [0, 2 pi) (bin k covers [k, k + 1) * 2 pi / n_bins)."""
    return int(math.floor((theta % (2 * math.pi)) / (2 * math.pi) * n_bins)) % n_bins


def angle_code(g: GraspLabel, n_bins: int = N_ANGLE_BINS) -> int:
    if g.mode == "unconstrained":
        return UNCONSTRAINED
    if g.mode == "symmetric":
        return SYMMETRIC_BASE + angle_bin(g.angle % math.pi, n_bins)
    return angle_bin(g.angle, n_bins)


def angle_bins(code: np.ndarray, n_bins: int = N_ANGLE_BINS) -> np.ndarray:
    """Angle codes (...,) -> multi-hot bins (n_bins, ...) float32."""
    code = np.asarray(code)
    k = np.arange(n_bins).reshape(-1, *([1] * code.ndim))
    sym = (code >= SYMMETRIC_BASE) & (code < UNCONSTRAINED)
    b = np.where(sym, code - SYMMETRIC_BASE, code)
    hit = (k == b) & (code >= 0) & (code < UNCONSTRAINED)
    hit |= sym & (k == b + n_bins // 2)
    hit |= code == UNCONSTRAINED
    return hit.astype(np.float32)


def _fill_rect(canvas: np.ndarray, corners: np.ndarray, value) -> None:
    cv2.fillConvexPoly(canvas, np.round(corners).astype(np.int32), value, lineType=cv2.LINE_8)


def render_aga_maps(
    grasps: list[GraspLabel],
    hw: tuple[int, int],
    band_length: float = 0.5,
    band_thickness: float = 0.8,
    width_scale: float = 200.0,
    n_bins: int = N_ANGLE_BINS,
) -> dict[str, np.ndarray]:
    """``confidence`` (H, W) float32, ``angle_code`` (H, W) int16, ``width`` (H, W) float32 (see module doc)."""
    h, w = hw
    owner = np.zeros((h, w), np.int32)  # 1 + index of the grasp owning the pixel
    for i, g in enumerate(grasps):
        corners = rect_corners(g.cx, g.cy, g.angle, max(band_length * g.width, 1.0), max(band_thickness * g.jaw, 1.0))
        _fill_rect(owner, corners, i + 1)
    codes = np.array([-1] + [angle_code(g, n_bins) for g in grasps], np.int16)
    widths = np.array([0.0] + [min(g.width / width_scale, 1.0) for g in grasps], np.float32)
    return {
        "confidence": (owner > 0).astype(np.float32),
        "angle_code": codes[owner],
        "width": widths[owner],
    }


def render_grconv_maps(grasps: list[GraspLabel], hw: tuple[int, int], width_clip: float = 150.0) -> dict:
    """GR-ConvNet targets: ``q``, ``cos``, ``sin``, ``width`` (H, W) float32 on each rectangle's middle third."""
    h, w = hw
    owner = np.zeros((h, w), np.int32)
    for i, g in enumerate(grasps):
        _fill_rect(owner, rect_corners(g.cx, g.cy, g.angle, max(g.width / 3, 1.0), max(g.jaw, 1.0)), i + 1)
    ang = np.array([0.0] + [g.angle for g in grasps])
    wid = np.array([0.0] + [min(g.width, width_clip) / width_clip for g in grasps], np.float32)
    q = (owner > 0).astype(np.float32)
    return {
        "q": q,
        "cos": (np.cos(2 * ang)[owner] * q).astype(np.float32),
        "sin": (np.sin(2 * ang)[owner] * q).astype(np.float32),
        "width": wid[owner],
    }
