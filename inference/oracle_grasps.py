"""End-cap grasps of lying short cylinders, added to the simulator's candidates for ``perception=oracle``.

The data set's analytic grasps (``sim_datagen.grasps``) close a lying cylinder across its diameter only. A
short cylinder (VE 55 mm, Niu 50 mm) also fits the 85 mm stroke along its axis, jaws on its two flat end caps;
that is the only top-down grasp of one lying against the tray wall or alongside a neighbour, where a finger
cannot go down beside it. The candidate is in the meta.json format, with the labels' finger-footprint
collision test (``collision_free``: nothing above the finger tips ``insertion_m`` below the grasp point in
both finger footprints), on the captured (noisy) depth: its 1st percentile per footprint.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from sim_datagen.catalog import DrugSpec
from sim_datagen.grasps import GraspParams
from sim_datagen.render import project


def _quat_to_mat(q) -> np.ndarray:
    w, x, y, z = (float(v) for v in q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def _rect(c, d, along, across) -> np.ndarray:
    n = np.array([-d[1], d[0]])
    pts = [c + s1 * d * along / 2 + s2 * n * across / 2 for s1, s2 in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
    return np.round(np.array(pts)).astype(np.int32)


def end_cap_grasp(spec: DrugSpec, pose: dict, mask: np.ndarray, depth_m: np.ndarray, K, T_world_cam,
                  gp: GraspParams | None = None, max_tilt_cos: float = 0.3) -> dict | None:
    """The end-cap candidate of a lying cylinder (None for boxes, upright or too long cylinders, or a grasp
    centre off the visible mask)."""
    gp = gp or GraspParams()
    if spec.shape != "cylinder":
        return None
    radius, half_len = spec.half_extents_m[0], spec.half_extents_m[2]
    length = 2 * half_len
    if length + 2 * gp.finger_clearance_m > gp.stroke_m:
        return None
    R = _quat_to_mat(pose["quat_wxyz"])
    axis = R[:, 2]
    if abs(axis[2]) > max_tilt_cos:
        return None
    horiz = np.array([axis[0], axis[1], 0.0])
    horiz /= np.linalg.norm(horiz)
    pos = np.asarray(pose["position_m"], float)
    top = pos + np.array([0.0, 0.0, radius])
    half_open = half_len + gp.finger_clearance_m + gp.finger_thickness_m / 2
    uvz = project(np.stack([top, top - horiz * half_open, top + horiz * half_open]), K, T_world_cam)
    h, w = mask.shape
    u, v = int(round(uvz[0, 0])), int(round(uvz[0, 1]))
    if not (1 <= u < w - 1 and 1 <= v < h - 1) or not mask[v - 1 : v + 2, u - 1 : u + 2].all():
        return None
    z = float(uvz[0, 2])
    fx = float(np.asarray(K)[0, 0])
    d_px = uvz[2, :2] - uvz[1, :2]
    d_px = d_px / max(float(np.linalg.norm(d_px)), 1e-9)
    foot = np.zeros((h, w), np.uint8)
    for j in (1, 2):
        cv2.fillConvexPoly(foot, _rect(uvz[j, :2], d_px, max(2.0, gp.finger_thickness_m * fx / z),
                                       gp.jaw_size_m * fx / z), 1)
    on = foot.astype(bool)
    inside = bool(on.any()) and bool(((uvz[1:, :2] >= 0) & (uvz[1:, :2] < [w, h])).all())
    seen = depth_m[on]
    seen = seen[np.isfinite(seen) & (seen > 0)]
    tip = z + gp.insertion_m - gp.depth_tolerance_m
    # the captured depth is noisy (D435 model): its 1st percentile is the footprint's top
    free = bool(inside and seen.size and np.percentile(seen, 1) >= tip)
    return {
        "center_px": [float(uvz[0, 0]), float(uvz[0, 1])],
        "angle_rad": float(math.atan2(d_px[1], d_px[0]) % math.pi),
        "width_px": float(length * fx / z),
        "width_m": float(length),
        "jaw_size_px": float(gp.jaw_size_m * fx / z),
        "jaw_size_m": float(gp.jaw_size_m),
        "mode": "end_cap",
        "depth_m": z,
        "collision_free": free,
        "on_top": True,
    }


def recheck_footprints(g: dict, mask: np.ndarray, depth_m: np.ndarray, K, gp: GraspParams | None = None) -> bool:
    """The labels' finger-footprint test (``sim_datagen.grasps.image_grasps``: nothing above the finger tips
    ``insertion_m`` below the grasp point in either finger footprint) redone with the target's own pixels left
    out. Seen in perspective away from the image centre, a drug's side faces fill the 2.5 mm between its edge
    and the open finger, so the labels mark even a lone drug in the open "not collision-free"; the analytic
    width already keeps the fingers off the drug itself. On the captured (noisy) depth: its 1st percentile per
    footprint, NaN skipped. True when both footprints are free."""
    gp = gp or GraspParams()
    z = float(g.get("depth_m") or 0.0)
    if z <= 0 or "width_m" not in g:
        return False
    fx = float(np.asarray(K)[0, 0])
    c = np.asarray(g["center_px"], float)
    d = np.array([math.cos(g["angle_rad"]), math.sin(g["angle_rad"])])
    half = (g["width_m"] / 2 + gp.finger_clearance_m + gp.finger_thickness_m / 2) * fx / z
    h, w = mask.shape
    tip = z + gp.insertion_m - gp.depth_tolerance_m
    for s in (-1.0, 1.0):
        p = c + s * d * half
        if not (0 <= p[0] < w and 0 <= p[1] < h):
            return False
        foot = np.zeros((h, w), np.uint8)
        cv2.fillConvexPoly(foot, _rect(p, d, max(2.0, gp.finger_thickness_m * fx / z), gp.jaw_size_m * fx / z), 1)
        on = foot.astype(bool) & ~mask
        seen = depth_m[on]
        seen = seen[np.isfinite(seen) & (seen > 0)]
        if seen.size and np.percentile(seen, 1) < tip:
            return False
    return True
