"""Analytic parallel-jaw grasp candidates for a settled drug, in the image of the top-down camera.

- box: the jaws close across the narrower horizontal side at the top face; candidates are spread along
  the longer horizontal axis (mode "symmetric", angle in [0, pi));
- lying/leaning cylinder: the jaws close across the diameter, candidates along the axis ("symmetric");
- upright cylinder: the cap can be grasped at any angle ("unconstrained"); a few angles are listed.

A candidate is kept only where its centre pixel lies on the instance's visible mask. ``collision_free``
checks both finger footprints against the rendered depth map: nothing (neighbour, tray wall) may be above
the finger tips once they are lowered ``insertion_m`` below the grasp point. The instance's own pixels are
left out of the footprints (``GRASP_LABELS_VERSION`` 2): seen in perspective, its side faces reach a pixel or
two beyond its top face, into a footprint that lies only ``finger_clearance_m`` beyond it, at depths within a
millimetre of the finger tips. Version 1 counted them, and so called blocked 136 on-top grasps of the v2 test
split that succeed in 98.8 % of physical trials (neighbour-blocked ones: 26 %). ``inference.grasp_check``
runs the same test on the captured depth. ``on_top``: no other instance covers the instance inside the grasp
rectangle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from sim_datagen.catalog import DrugSpec
from sim_datagen.render import project

Z = np.array([0.0, 0.0, 1.0])
# meta.json ``grasp_labels``: 2 = the instance's own pixels left out of the finger footprints (module docstring)
GRASP_LABELS_VERSION = 2


@dataclass
class GraspParams:
    stroke_m: float = 0.085
    jaw_size_m: float = 0.02  # finger pad extent perpendicular to the closing direction
    finger_thickness_m: float = 0.01  # finger extent along the closing direction
    finger_clearance_m: float = 0.0025  # gap between each open finger and the object
    insertion_m: float = 0.015  # how far the finger tips go below the grasp point
    upright_cos: float = 0.9  # |axis . z| above this: an upright cylinder
    n_along: int = 3  # candidates along the object axis
    n_angles_unconstrained: int = 3
    depth_tolerance_m: float = 0.003


def support_width(spec: DrugSpec, R: np.ndarray, d: np.ndarray) -> float:
    """Extent of the object along the unit direction d (world)."""
    hx, hy, hz = spec.half_extents_m
    local = R.T @ d
    if spec.shape == "box":
        return float(2 * (hx * abs(local[0]) + hy * abs(local[1]) + hz * abs(local[2])))
    axial = abs(local[2])
    return float(2 * (hx * math.sqrt(max(0.0, 1 - axial * axial)) + hz * axial))


def _horizontal(v: np.ndarray) -> np.ndarray | None:
    h = np.array([v[0], v[1], 0.0])
    n = np.linalg.norm(h)
    return h / n if n > 1e-6 else None


def _top_height(spec: DrugSpec, R: np.ndarray) -> float:
    """Height of the object's highest point above its centre."""
    return support_width(spec, R, Z) / 2


def analytic_grasps(spec: DrugSpec, pos: np.ndarray, R: np.ndarray, gp: GraspParams):
    """World-frame candidates: list of (centre_xyz, closing_dir_xyz or None for unconstrained, width_m, mode)."""
    top = pos + Z * _top_height(spec, R)
    out = []
    if spec.shape == "cylinder" and abs(R[:, 2] @ Z) > gp.upright_cos:
        for k in range(gp.n_angles_unconstrained):
            a = math.pi * k / gp.n_angles_unconstrained
            out.append(
                (top, np.array([math.cos(a), math.sin(a), 0.0]), 2 * spec.half_extents_m[0], "unconstrained")
            )
        return out
    if spec.shape == "cylinder":
        axis = _horizontal(R[:, 2])
        half_len = spec.half_extents_m[2]
    else:
        # the two body axes closest to horizontal; the longer one is the object axis
        tilt = np.abs(R.T @ Z)
        horiz = [i for i in np.argsort(tilt)[:2]]
        hx = spec.half_extents_m
        long_i = max(horiz, key=lambda i: hx[i])
        axis = _horizontal(R[:, long_i])
        half_len = hx[long_i]
    if axis is None:
        return out
    close = np.cross(Z, axis)
    width = support_width(spec, R, close)
    if width + 2 * gp.finger_clearance_m > gp.stroke_m:
        return out
    along_len = support_width(spec, R, axis) / 2
    reach = max(0.0, min(half_len, along_len) - gp.jaw_size_m / 2) * 0.6
    offsets = np.linspace(-reach, reach, gp.n_along) if gp.n_along > 1 else [0.0]
    for t in offsets:
        centre = pos + axis * t
        # top surface above this point (the object's top is flat or a ridge along its axis)
        centre = np.array([centre[0], centre[1], top[2]])
        out.append((centre, close, width, "symmetric"))
    return out


def _jaw_polygon(c_px: np.ndarray, d_px: np.ndarray, along_px: float, across_px: float) -> np.ndarray:
    n_px = np.array([-d_px[1], d_px[0]])
    corners = [
        c_px + s1 * d_px * along_px / 2 + s2 * n_px * across_px / 2
        for s1, s2 in ((-1, -1), (1, -1), (1, 1), (-1, 1))
    ]
    return np.round(np.array(corners)).astype(np.int32)


def image_grasps(
    spec: DrugSpec,
    pos: np.ndarray,
    R: np.ndarray,
    gp: GraspParams,
    K: np.ndarray,
    T_world_cam: np.ndarray,
    visible: np.ndarray,
    covered: np.ndarray,
    depth_m: np.ndarray,
) -> list[dict]:
    """Image-plane grasp candidates of one instance, in the meta.json schema.

    ``visible``: the instance's visible mask; ``covered``: its pixels hidden by other drugs; ``depth_m``: the
    rendered scene depth (metres along the optical axis)."""
    h, w = visible.shape
    fx = K[0, 0]
    out = []
    for centre, close, width_m, mode in analytic_grasps(spec, pos, R, gp):
        half_open = width_m / 2 + gp.finger_clearance_m + gp.finger_thickness_m / 2
        pts = np.stack([centre, centre - close * half_open, centre + close * half_open])
        uvz = project(pts, K, T_world_cam)
        c = uvz[0, :2]
        u, v = int(round(c[0])), int(round(c[1]))
        if not (1 <= u < w - 1 and 1 <= v < h - 1) or not visible[v - 1 : v + 2, u - 1 : u + 2].all():
            continue
        z = float(uvz[0, 2])
        d_px = uvz[2, :2] - uvz[1, :2]
        jaw_dist_px = float(np.linalg.norm(d_px))
        d_px = d_px / max(jaw_dist_px, 1e-9)
        angle = math.atan2(d_px[1], d_px[0]) % math.pi
        width_px = width_m * fx / z
        jaw_px = gp.jaw_size_m * fx / z
        thick_px = max(2.0, gp.finger_thickness_m * fx / z)
        # both finger footprints must be free down to the finger-tip depth
        tip_depth = z + gp.insertion_m - gp.depth_tolerance_m
        foot = np.zeros((h, w), np.uint8)
        for j in (1, 2):
            cv2.fillConvexPoly(foot, _jaw_polygon(uvz[j, :2], d_px, thick_px, jaw_px), 1)
        on_foot = foot.astype(bool)
        inside = on_foot.any() and _inside(uvz[1:, :2], w, h)
        collision_free = bool(inside and (depth_m[on_foot & ~visible] >= tip_depth).all())
        # covered inside the grasp rectangle?
        rect = np.zeros((h, w), np.uint8)
        cv2.fillConvexPoly(rect, _jaw_polygon(c, d_px, jaw_dist_px, jaw_px), 1)
        on_top = bool(not (rect.astype(bool) & covered).any())
        out.append(
            {
                "center_px": [float(c[0]), float(c[1])],
                "angle_rad": float(angle),
                "width_px": float(width_px),
                "width_m": float(width_m),
                "jaw_size_px": float(jaw_px),
                "jaw_size_m": float(gp.jaw_size_m),
                "mode": mode,
                "depth_m": z,
                "collision_free": collision_free,
                "on_top": on_top,
            }
        )
    return out


def _inside(uv: np.ndarray, w: int, h: int) -> bool:
    return bool(
        (uv[:, 0] >= 0).all() and (uv[:, 0] < w).all() and (uv[:, 1] >= 0).all() and (uv[:, 1] < h).all()
    )
