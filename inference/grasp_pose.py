"""Pixel grasp -> 3-D top-down grasp pose (pure numpy): the "3-D grasp" step of the pipeline (issue 10) and
of the physical grasp trials (issue 9).

Conventions (shared with ``sim_datagen.grasps.image_grasps``, the meta.json labels):

- ``Grasp2D.center_px`` = (u, v) in the full 640x480 frame; ``angle_rad`` = angle of the jaw-closing line in
  the image, ``atan2(dv, du) mod pi`` (u right, v down); ``width_px`` = object width across the jaws.
- Camera: ``T_world_cam`` is camera-to-world with OpenCV axes (x right, y down, z forward), ``K`` the 3x3
  intrinsics; a pixel at depth z (metres along the optical axis) is ``T_world_cam @ (z K^-1 [u, v, 1])``.
- The labels' grasp point lies on the object's top surface (meta.json ``depth_m`` = its camera depth) and
  the finger tips go ``insertion_m`` = 15 mm below it. The TCP of ``inference.sim.gripper`` is the pad centre,
  ``pad_height_m / 2`` = 10 mm above the tips, so the TCP target is ``grasp_depth_m`` = 5 mm below the
  surface seen at the grasp point.
- TCP frame (top down): z = world -z (the approach), y = jaw closing direction, x = y cross z;
  ``R = Rz(yaw) @ R_TOP_DOWN``, so ``yaw`` is the world angle of the jaw-closing line. A parallel jaw is
  symmetric under a half turn: the yaw nearest ``reference_yaw`` is returned (the wrist does not unwind).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

# TCP orientation at yaw 0: approach (z) = world -z, jaw closing direction (y) = world +x.
R_TOP_DOWN = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
APPROACH_WORLD = np.array([0.0, 0.0, -1.0])


class GraspPoseError(ValueError):
    """A pixel grasp that cannot become a 3-D grasp (no depth, off the image, too wide for the stroke)."""


@dataclass
class Grasp2D:
    """One grasp in image pixels of the full frame (meta.json convention, see the module docstring)."""

    center_px: tuple[float, float]  # (u, v)
    angle_rad: float  # jaw-closing line in the image, mod pi
    width_px: float  # object width across the jaws
    score: float = 1.0
    jaw_size_px: float | None = None

    @classmethod
    def from_meta(cls, g: dict) -> Grasp2D:
        """From one meta.json ``instances[*].grasps[*]`` entry."""
        return cls(
            center_px=(float(g["center_px"][0]), float(g["center_px"][1])),
            angle_rad=float(g["angle_rad"]),
            width_px=float(g["width_px"]),
            jaw_size_px=float(g["jaw_size_px"]) if g.get("jaw_size_px") is not None else None,
        )


@dataclass
class Grasp3D:
    position_world: np.ndarray  # (3,) TCP target at the grasp
    yaw_rad: float  # about world z, half-turn wrapped near the reference
    opening_m: float  # width + margin, clipped to the stroke
    depth_m: float  # robust camera depth of the surface at the grasp point
    T_world_tcp: np.ndarray  # (4, 4) top down
    width_m: float = 0.0  # object width across the jaws (from width_px at depth_m)
    surface_world: np.ndarray = field(default_factory=lambda: np.zeros(3))  # (3,) seen surface point

    def pregrasp(self, height_m: float) -> np.ndarray:
        """4x4 TCP pose ``height_m`` above the grasp (back along the approach)."""
        T = self.T_world_tcp.copy()
        T[:3, 3] = self.position_world - APPROACH_WORLD * height_m
        return T


def tcp_rotation(yaw_rad: float) -> np.ndarray:
    """(3, 3) top-down TCP orientation with the jaw-closing line at world angle ``yaw_rad``."""
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    Rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return Rz @ R_TOP_DOWN


def wrap_half_turn(yaw_rad: float, reference_rad: float = 0.0) -> float:
    """The yaw equivalent to ``yaw_rad`` under a half turn that lies within pi/2 of ``reference_rad``."""
    return float(reference_rad + (yaw_rad - reference_rad + math.pi / 2) % math.pi - math.pi / 2)


def pixel_to_world(u: float, v: float, z: float, K: np.ndarray, T_world_cam: np.ndarray) -> np.ndarray:
    """(3,) world point of pixel (u, v) at optical-axis depth z."""
    p_cam = z * np.linalg.solve(np.asarray(K, float), np.array([u, v, 1.0]))
    T = np.asarray(T_world_cam, float)
    return T[:3, :3] @ p_cam + T[:3, 3]


def robust_depth(
    depth_m: np.ndarray,
    u: float,
    v: float,
    mask: np.ndarray | None = None,
    radius_px: float = 6.0,
    min_valid: int = 5,
) -> float:
    """Median of the valid depth (finite, > 0) within ``radius_px`` of (u, v), on ``mask`` where given."""
    h, w = depth_m.shape
    r = int(math.ceil(radius_px))
    u0, v0 = int(round(u)), int(round(v))
    x0, x1, y0, y1 = max(0, u0 - r), min(w, u0 + r + 1), max(0, v0 - r), min(h, v0 + r + 1)
    win = np.asarray(depth_m[y0:y1, x0:x1], dtype=np.float64)
    yy, xx = np.mgrid[y0:y1, x0:x1]
    near = (xx - u) ** 2 + (yy - v) ** 2 <= radius_px**2
    if mask is not None:
        on = near & mask[y0:y1, x0:x1].astype(bool)
        if not on.any():
            raise GraspPoseError(
                f"grasp centre ({u:.1f}, {v:.1f}) is not on the target mask (no mask pixel within "
                f"{radius_px:g} px): the grasp belongs to another object or the mask is wrong"
            )
        near = on
    vals = win[near]
    vals = vals[np.isfinite(vals) & (vals > 0)]
    if vals.size < min_valid:
        raise GraspPoseError(
            f"no valid depth near the grasp centre ({u:.1f}, {v:.1f}): {vals.size} valid pixels of "
            f"{int(near.sum())} within {radius_px:g} px (need {min_valid}); depth is NaN/0 there -- "
            "re-capture the frame or pick another grasp"
        )
    return float(np.median(vals))


def grasp_to_world(
    g: Grasp2D,
    depth_m: np.ndarray,
    K,
    T_world_cam,
    mask: np.ndarray | None = None,
    margin_m: float = 0.01,
    reference_yaw: float = 0.0,
    stroke_m: float = 0.085,
    grasp_depth_m: float = 0.005,
    depth_radius_px: float = 6.0,
) -> Grasp3D:
    """The 3-D top-down grasp of pixel grasp ``g``.

    ``depth_m``: (H, W) float metres, NaN or 0 = invalid; ``mask``: the target's (H, W) mask (robust depth
    only over it); ``margin_m``: total extra opening beyond the object width; ``grasp_depth_m``: TCP below
    the seen surface. Raises GraspPoseError for a grasp off the image, no valid depth, or an object wider
    than the stroke.
    """
    depth_m = np.asarray(depth_m)
    if depth_m.ndim != 2 or not np.issubdtype(depth_m.dtype, np.floating):
        raise GraspPoseError(
            f"depth must be an (H, W) float array in metres (NaN = invalid), got {depth_m.dtype} "
            f"{depth_m.shape}; divide a uint16 millimetre depth.png by 1000 and set 0 to NaN"
        )
    if mask is not None and mask.shape != depth_m.shape:
        raise GraspPoseError(f"mask shape {mask.shape} does not match the depth shape {depth_m.shape}")
    u, v = (float(c) for c in g.center_px)
    h, w = depth_m.shape
    vals = (u, v, g.angle_rad, g.width_px)
    if not all(math.isfinite(x) for x in vals):
        raise GraspPoseError(
            f"grasp has non-finite values: centre ({u}, {v}), angle {g.angle_rad}, width {g.width_px}"
        )
    if not (0 <= u < w and 0 <= v < h):
        raise GraspPoseError(f"grasp centre ({u:.1f}, {v:.1f}) is off the {w}x{h} image")
    if g.width_px <= 0:
        raise GraspPoseError(f"grasp width {g.width_px} px must be > 0")
    z = robust_depth(depth_m, u, v, mask, depth_radius_px)
    surface = pixel_to_world(u, v, z, K, T_world_cam)
    d = np.array([math.cos(g.angle_rad), math.sin(g.angle_rad)]) * (g.width_px / 2)
    p1 = pixel_to_world(u - d[0], v - d[1], z, K, T_world_cam)
    p2 = pixel_to_world(u + d[0], v + d[1], z, K, T_world_cam)
    closing = p2 - p1
    width_m = float(np.linalg.norm(closing))
    if width_m >= stroke_m:
        raise GraspPoseError(
            f"object width {width_m * 1000:.1f} mm across the jaws ({g.width_px:.1f} px at {z:.3f} m) is beyond "
            f"the {stroke_m * 1000:.0f} mm stroke: grasp it across its narrower side"
        )
    if math.hypot(closing[0], closing[1]) < 1e-9:
        raise GraspPoseError("the jaw-closing line is parallel to the approach: not a top-down grasp")
    yaw = wrap_half_turn(math.atan2(closing[1], closing[0]), reference_yaw)
    position = surface + APPROACH_WORLD * grasp_depth_m
    T = np.eye(4)
    T[:3, :3] = tcp_rotation(yaw)
    T[:3, 3] = position
    return Grasp3D(
        position_world=position,
        yaw_rad=yaw,
        opening_m=float(min(width_m + margin_m, stroke_m)),
        depth_m=z,
        T_world_tcp=T,
        width_m=width_m,
        surface_world=surface,
    )
