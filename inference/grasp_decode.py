"""Decode grasp-network maps into grasp rectangles (numpy + OpenCV + skimage; no torch).

AFFGA-Net / IAFFGA-Net (REFERENCE.md "AFFGA-Net", Decoding): Gaussian sigma = 1 on the confidence and the width
maps, then the best peak (top-1) or ``peak_local_max`` (top-k); at each peak the angle is the best of the 120 bins
(bin centre, taken modulo pi: a parallel-jaw grasp is symmetric) and the width is map x ``width_scale`` (200 px).
The angle map may come at a lower resolution (the exported net gives its logits at stride 2): it is sampled
bilinearly at the peak, which equals upsampling it first.

GR-ConvNet (REFERENCE.md "The Cornell rectangle metric", Decoding): Q, cos and sin smoothed with sigma = 2, the
width with sigma = 1, peaks by ``peak_local_max`` (min_distance 20, threshold 0.2 for top-k), theta = atan2(sin,
cos) / 2, width = map x 150 px.

A rectangle's length is the width; its height is ``jaw_px`` when given, else length / 2 (the Cornell convention).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np


@dataclass
class GraspRect:
    cx: float
    cy: float
    angle: float  # jaw-closing direction in [0, pi), image coordinates (v down)
    width: float  # px, along the closing line
    height: float  # px, across it
    score: float

    def corners(self) -> np.ndarray:
        d = np.array([math.cos(self.angle), math.sin(self.angle)])
        n = np.array([-d[1], d[0]])
        c = np.array([self.cx, self.cy])
        return np.stack(
            [
                c + s1 * d * self.width / 2 + s2 * n * self.height / 2
                for s1, s2 in ((-1, -1), (1, -1), (1, 1), (-1, 1))
            ]
        )


def smooth(m: np.ndarray, sigma: float) -> np.ndarray:
    m = np.asarray(m, np.float32)
    return cv2.GaussianBlur(m, (0, 0), sigma) if sigma > 0 else m


def find_peaks(
    score: np.ndarray, top_k: int = 1, min_distance: int = 10, threshold: float = 0.0
) -> np.ndarray:
    """(K, 2) (y, x) peaks, best first. top-1 is the global maximum (also when it is below ``threshold``: the
    caller decides what a low score means); top-k uses ``skimage.feature.peak_local_max``."""
    if top_k <= 1:
        return np.array([np.unravel_index(int(np.argmax(score)), score.shape)])
    from skimage.feature import peak_local_max

    pk = peak_local_max(score, min_distance=min_distance, threshold_abs=threshold, num_peaks=top_k)
    if len(pk) == 0:
        pk = np.array([np.unravel_index(int(np.argmax(score)), score.shape)])
    return pk


def bilinear_at(maps: np.ndarray, y: float, x: float, hw: tuple[int, int]) -> np.ndarray:
    """(C,) values of ``maps`` (C, h, w) at full-resolution pixel (y, x) of an (H, W) image, as bilinear
    upsampling with half-pixel centres (``align_corners=False``) would give there."""
    c, h, w = maps.shape
    H, W = hw
    sy, sx = max((y + 0.5) * h / H - 0.5, 0.0), max((x + 0.5) * w / W - 0.5, 0.0)
    y0, x0 = min(int(sy), h - 1), min(int(sx), w - 1)
    y1, x1 = min(y0 + 1, h - 1), min(x0 + 1, w - 1)
    fy, fx = sy - y0, sx - x0
    top = maps[:, y0, x0] * (1 - fx) + maps[:, y0, x1] * fx
    bot = maps[:, y1, x0] * (1 - fx) + maps[:, y1, x1] * fx
    return top * (1 - fy) + bot * fy


def decode_aga(
    confidence: np.ndarray, angle: np.ndarray, width: np.ndarray, top_k: int = 1, sigma: float = 1.0,
    width_scale: float = 200.0, min_distance: int = 10, threshold: float = 0.1, jaw_px: float | None = None,
) -> list[GraspRect]:  # fmt: skip
    """``confidence`` (H, W) and ``width`` (H, W) in [0, 1]; ``angle`` (bins, h, w) logits or probabilities."""
    conf = smooth(np.squeeze(confidence), sigma)
    wid = smooth(np.squeeze(width), sigma)
    angle = np.asarray(angle)
    angle = angle.reshape(angle.shape[-3:])
    bins = angle.shape[0]
    out = []
    for y, x in find_peaks(conf, top_k, min_distance, threshold):
        k = int(np.argmax(bilinear_at(angle, float(y), float(x), conf.shape)))
        theta = ((k + 0.5) * 2 * math.pi / bins) % math.pi
        w = float(wid[y, x]) * width_scale
        out.append(GraspRect(float(x), float(y), theta, w, jaw_px or w / 2, float(conf[y, x])))
    return out


def decode_grconv(
    q: np.ndarray, cos: np.ndarray, sin: np.ndarray, width: np.ndarray, top_k: int = 1, sigma_q: float = 2.0,
    sigma_angle: float = 2.0, sigma_width: float = 1.0, width_scale: float = 150.0, min_distance: int = 20,
    threshold: float = 0.2, jaw_px: float | None = None,
) -> list[GraspRect]:  # fmt: skip
    qs = smooth(np.squeeze(q), sigma_q)
    c, s = smooth(np.squeeze(cos), sigma_angle), smooth(np.squeeze(sin), sigma_angle)
    wid = smooth(np.squeeze(width), sigma_width)
    out = []
    for y, x in find_peaks(qs, top_k, min_distance, threshold):
        theta = (0.5 * math.atan2(float(s[y, x]), float(c[y, x]))) % math.pi
        w = max(float(wid[y, x]), 0.0) * width_scale
        out.append(GraspRect(float(x), float(y), theta, w, jaw_px or w / 2, float(qs[y, x])))
    return out


def decode(outputs: dict[str, np.ndarray], kind: str, top_k: int = 1, **kw) -> list[GraspRect]:
    """Decode one image's outputs (batch dimension squeezed) by network ``kind`` (aga | grconv)."""
    if kind == "aga":
        return decode_aga(outputs["confidence"], outputs["angle"], outputs["width"], top_k, **kw)
    if kind == "grconv":
        return decode_grconv(outputs["q"], outputs["cos"], outputs["sin"], outputs["width"], top_k, **kw)
    raise ValueError(f"decode kind={kind!r}: choose aga or grconv")


def draw_rects(image: np.ndarray, preds: list, gts: list = (), thickness: int = 1) -> np.ndarray:
    """RGB copy of ``image`` with ground-truth rectangles (red) and predicted ones (green, jaw sides thicker)."""
    out = np.ascontiguousarray(image.copy())
    for g in gts:
        cv2.polylines(out, [np.round(g.corners()).astype(np.int32)], True, (255, 60, 60), thickness)
    for p in preds:
        c = np.round(p.corners()).astype(np.int32)
        cv2.polylines(out, [c], True, (60, 255, 60), thickness)
        cv2.line(out, tuple(c[0]), tuple(c[3]), (60, 255, 60), thickness + 1)  # the two jaws
        cv2.line(out, tuple(c[1]), tuple(c[2]), (60, 255, 60), thickness + 1)
    return out
