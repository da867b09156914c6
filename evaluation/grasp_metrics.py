"""The Cornell rectangle metric (REFERENCE.md "The Cornell rectangle metric").

A predicted rectangle is correct when, for some ground-truth rectangle, both hold:
- the angle difference is <= 30 deg, taken modulo pi for a symmetric grasp (modulo 2 pi for a one-way grasp;
  any angle matches an unconstrained one, e.g. the cap of an upright bottle);
- the IoU is > 0.25, computed by rasterising both polygons with OpenCV.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from datasets.grasp_maps import GraspLabel

ANGLE_TOL = math.radians(30.0)
IOU_MIN = 0.25


def angle_diff(a: float, b: float, period: float = math.pi) -> float:
    """Smallest |a - b| modulo ``period`` (in [0, period / 2])."""
    d = (a - b) % period
    return min(d, period - d)


def polygon_iou(p: np.ndarray, q: np.ndarray, resolution: float = 4.0) -> float:
    """IoU of two convex polygons (4, 2) by rasterising both on a common canvas, ``resolution`` cells per pixel."""
    pts = np.concatenate([p, q])
    lo = np.floor(pts.min(0)) - 1
    size = np.ceil((pts.max(0) - lo + 1) * resolution).astype(int)
    a = np.zeros((size[1], size[0]), np.uint8)
    b = np.zeros_like(a)
    cv2.fillPoly(a, [np.round((p - lo) * resolution).astype(np.int32)], 1)
    cv2.fillPoly(b, [np.round((q - lo) * resolution).astype(np.int32)], 1)
    inter = np.count_nonzero(a & b)
    union = np.count_nonzero(a | b)
    return inter / union if union else 0.0


def angle_matches(pred_angle: float, gt: GraspLabel, tol: float = ANGLE_TOL) -> bool:
    if gt.mode == "unconstrained":
        return True
    period = 2 * math.pi if gt.mode == "one_way" else math.pi
    return angle_diff(pred_angle, gt.angle, period) <= tol + 1e-9


def rectangle_correct(pred, gts: list[GraspLabel], tol: float = ANGLE_TOL, iou_min: float = IOU_MIN) -> bool:
    """``pred``: anything with cx, cy, angle, width, height (``inference.grasp_decode.GraspRect``)."""
    p = pred.corners()
    for g in gts:
        if angle_matches(pred.angle, g, tol) and polygon_iou(p, g.corners()) > iou_min:
            return True
    return False
