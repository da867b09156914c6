"""Pixel grasp -> 3-D top-down grasp pose (pure numpy): the "3-D grasp" step of the pipeline (issue 10) and
of the physical grasp trials (issue 9).

Conventions (shared with ``sim_datagen.grasps.image_grasps``, the meta.json labels):

- ``Grasp2D.center_px`` = (u, v) in the full 640x480 frame; ``angle_rad`` = angle of the jaw-closing line in
  the image, ``atan2(dv, du) mod pi`` (u right, v down); ``width_px`` = object width across the jaws.
- Camera: ``T_world_cam`` is camera-to-world with OpenCV axes (x right, y down, z forward), ``K`` the 3x3
  intrinsics; a pixel at depth z (metres along the optical axis) is ``T_world_cam @ (z K^-1 [u, v, 1])``.
- The labels' grasp point lies on the object's top surface (meta.json ``depth_m`` = the camera depth of
  its highest point); their ``collision_free`` checks the finger footprints down to 15 mm below it. Here the
  finger tips go as deep as the depth map under the finger footprints allows (``JawGeometry``: 10-30 mm
  below the surface seen at the grasp point), so the pads reach the equator of a lying cylinder. The TCP of
  ``inference.sim.gripper`` is the pad centre, ``pad_height_m / 2`` = 10 mm above the tips.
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
    insertion_m: float = 0.015  # finger tips below the seen surface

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


def world_to_pixel(p_world: np.ndarray, K: np.ndarray, T_world_cam: np.ndarray) -> np.ndarray:
    """(2,) pixel (u, v) of a world point."""
    T = np.asarray(T_world_cam, float)
    p = T[:3, :3].T @ (np.asarray(p_world, float) - T[:3, 3])
    uvw = np.asarray(K, float) @ p
    return uvw[:2] / uvw[2]


def mask_chord(
    mask: np.ndarray, depth_m: np.ndarray, c_px, d_px, K, T_world_cam, max_px: float, gap_px: float = 2.0,
    top_z: float | None = None, top_tolerance_m: float = 0.0,
) -> tuple[np.ndarray, np.ndarray] | None:
    """World points of the two ends of the mask's chord through ``c_px`` along ``d_px`` (each end
    back-projected with the depth of the mask pixels next to it, so the side faces seen in perspective give
    the object's true horizontal extent); None if ``c_px`` is off the mask.

    With ``top_tolerance_m`` > 0 the chord goes on past the mask over the depth pixels whose world z is within
    that of ``top_z`` (the target's top seen at the grasp centre): the same flat top, which an under-segmenting
    mask leaves out (a box's plain white face), so the jaws open around the whole top, not onto it (ours)."""
    h, w = mask.shape
    ends = []
    for s in (-1.0, 1.0):
        last, t, off, on_top = None, 0.0, 0.0, False
        while t <= max_px:
            x, y = c_px[0] + s * d_px[0] * t, c_px[1] + s * d_px[1] * t
            xi, yi = int(round(x)), int(round(y))
            inside = 0 <= xi < w and 0 <= yi < h
            if inside and mask[yi, xi]:
                last, off, on_top = (x, y), 0.0, False
            elif inside and top_tolerance_m > 0 and last is not None and _at_height(
                depth_m, x, y, K, T_world_cam, top_z, top_tolerance_m
            ):
                last, off, on_top = (x, y), 0.0, True
            else:
                off += 0.5
                if off > gap_px:
                    break
            t += 0.5
        if last is None:
            return None
        ends.append((last, on_top))
    out = []
    for (x, y), on_top in ends:
        try:
            z = robust_depth(depth_m, x, y, None if on_top else mask, radius_px=1.0 if on_top else 3.0, min_valid=1)
        except GraspPoseError:
            return None
        out.append(pixel_to_world(x, y, z, K, T_world_cam))
    return out[0], out[1]


def _at_height(depth_m, x: float, y: float, K, T_world_cam, z_world: float | None, tol_m: float) -> bool:
    """Is the depth pixel at (x, y) valid and its world point within ``tol_m`` of the height ``z_world``?"""
    d = float(depth_m[int(round(y)), int(round(x))])
    if z_world is None or not (math.isfinite(d) and d > 0):
        return False
    return abs(float(pixel_to_world(x, y, d, K, T_world_cam)[2]) - z_world) <= tol_m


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


@dataclass
class JawGeometry:
    """What ``grasp_to_world`` needs of the gripper (``GripperParams.jaw_geometry()``) and how deep it may
    go: the finger tips go ``max_insertion_m`` below the seen surface, less where the depth under a finger's
    footprint (the floor, a neighbour, the tray wall) is higher: the fingers never go into what the camera
    sees (a blocked footprint gives a shallow grasp, not a collision)."""

    pad_height_m: float = 0.02  # TCP (pad centre) -> finger tips
    finger_thickness_m: float = 0.01  # footprint along the closing direction
    pad_width_m: float = 0.02  # footprint across it
    max_insertion_m: float = 0.03
    tip_clearance_m: float = 0.002  # tips stay this far above the highest point seen under a finger
    min_margin_m: float = 0.004  # the opening may shrink to width + this to clear a finger footprint
    footprint_percentile: float = 5.0  # robust "highest point" under a finger: the 95th height percentile
    centre_on_mask: bool = True  # centre the jaws on the target mask's chord along the closing line
    fixed_insertion_m: float | None = (
        None  # set: tips this far below the surface, depth under the fingers ignored
    )
    min_chord_frac: float = 0.7  # ... when the chord spans at least this fraction of the grasp width
    max_chord_over_stroke_m: float = 0.005  # a chord longer than stroke + this: the drug cannot fit between
    # the open jaws (a grasp closing along a box's length); GraspPoseError, so the next candidate is tried
    # > 0: the chord also runs on past the mask over the depth at the target's top height (within this;
    # ``mask_chord``): a mask that misses part of the top no longer puts a finger onto it; 0 = the mask only
    top_continuation_m: float = 0.0


def scene_points(depth_m: np.ndarray, c_px, radius_px: float, K, T_world_cam) -> np.ndarray:
    """(N, 3) world points of the valid depth pixels within ``radius_px`` of ``c_px``."""
    h, w = depth_m.shape
    r = int(math.ceil(radius_px))
    u0, v0 = int(round(c_px[0])), int(round(c_px[1]))
    x0, x1, y0, y1 = max(0, u0 - r), min(w, u0 + r + 1), max(0, v0 - r), min(h, v0 + r + 1)
    z = np.asarray(depth_m[y0:y1, x0:x1], dtype=np.float64)
    yy, xx = np.mgrid[y0:y1, x0:x1]
    ok = np.isfinite(z) & (z > 0)
    uv1 = np.stack([xx[ok], yy[ok], np.ones(int(ok.sum()))]).astype(np.float64)
    p_cam = np.linalg.solve(np.asarray(K, float), uv1) * z[ok]
    T = np.asarray(T_world_cam, float)
    return (T[:3, :3] @ p_cam).T + T[:3, 3]


def grasp_to_world(
    g: Grasp2D,
    depth_m: np.ndarray,
    K,
    T_world_cam,
    mask: np.ndarray | None = None,
    margin_m: float = 0.01,
    reference_yaw: float = 0.0,
    stroke_m: float = 0.085,
    jaw: JawGeometry | None = None,
    depth_radius_px: float = 6.0,
) -> Grasp3D:
    """The 3-D top-down grasp of pixel grasp ``g``.

    ``depth_m``: (H, W) float metres, NaN or 0 = invalid; ``mask``: the target's (H, W) mask (robust depth
    only over it); ``margin_m``: total extra opening beyond the object width.

    Jaw centring (with a ``mask``, ``jaw.centre_on_mask``): the jaws are moved along the closing line onto
    the middle of the mask's chord, whose ends are back-projected with their own depth; a grasp point
    labelled at an object's top height, or predicted a few pixels off, would otherwise put one finger onto
    the object. The opening then covers the larger of the grasp width and the chord.

    Jaw depth (``jaw``): the depth pixels around the grasp are back-projected to world points; for openings
    from ``width + margin_m`` down to ``width + jaw.min_margin_m`` (clipped to the stroke), the points whose
    horizontal position lies in a finger's footprint are the obstacles under it, and the tips may go down to
    ``jaw.tip_clearance_m`` above the highest one, at most ``jaw.max_insertion_m`` below the surface. The
    opening that lets the tips go deepest (the widest among equals) is chosen. The TCP (pad centre) is
    ``pad_height_m / 2`` above the tips.

    Raises GraspPoseError for a grasp off the image, no valid depth, or an object wider than the stroke.
    """
    jaw = jaw or JawGeometry()
    K = np.asarray(K, dtype=np.float64)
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
    d_px = np.array([math.cos(g.angle_rad), math.sin(g.angle_rad)])
    d = d_px * (g.width_px / 2)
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
    unit = np.array([closing[0], closing[1], 0.0]) / math.hypot(closing[0], closing[1])
    span_m = width_m
    c_px = (u, v)
    if mask is not None and jaw.centre_on_mask:
        chord = mask_chord(mask, depth_m, (u, v), d_px, K, T_world_cam, max_px=2 * g.width_px + 10,
                           top_z=float(surface[2]), top_tolerance_m=jaw.top_continuation_m)
        if chord is not None:
            ext = float(abs((chord[1] - chord[0]) @ unit))
            if ext > stroke_m + jaw.max_chord_over_stroke_m:
                raise GraspPoseError(
                    f"the target spans {ext * 1000:.0f} mm along the jaw-closing line, beyond the "
                    f"{stroke_m * 1000:.0f} mm stroke: the jaws cannot close around it (a grasp along its length)"
                )
            if ext >= jaw.min_chord_frac * width_m:  # the mask shows the object's extent: centre on it
                surface = surface + unit * (float((chord[0] + chord[1]) / 2 @ unit) - float(surface @ unit))
                span_m = max(width_m, ext)
                c_px = tuple(world_to_pixel(surface, K, T_world_cam))
    reach_px = (min(span_m + margin_m, stroke_m) / 2 + jaw.finger_thickness_m + 0.01) * K[0, 0] / z
    points = scene_points(depth_m, c_px, 1.3 * reach_px, K, T_world_cam)
    opening, insertion = _place_jaws(points, surface, unit, span_m, margin_m, stroke_m, jaw)
    position = surface + APPROACH_WORLD * (insertion - jaw.pad_height_m / 2)
    T = np.eye(4)
    T[:3, :3] = tcp_rotation(yaw)
    T[:3, 3] = position
    return Grasp3D(
        position_world=position,
        yaw_rad=yaw,
        opening_m=opening,
        depth_m=z,
        T_world_tcp=T,
        width_m=width_m,
        surface_world=surface,
        insertion_m=insertion,
    )


def _place_jaws(points, surface, unit, width_m, margin_m, stroke_m, jaw: JawGeometry):
    """(opening, insertion) of the jaws, see ``grasp_to_world``. ``points``: (N, 3) world points seen around
    the grasp; ``unit``: horizontal jaw-closing direction. A point is under a finger when its horizontal
    position falls in the finger's footprint (so side faces seen in perspective are where they really are)."""
    hi = min(width_m + margin_m, stroke_m)
    lo = min(width_m + min(jaw.min_margin_m, margin_m), hi)
    if jaw.fixed_insertion_m is not None:
        return float(hi), float(jaw.fixed_insertion_m)
    along = np.array([-unit[1], unit[0], 0.0])
    rel = points - surface
    c, a = rel @ unit, np.abs(rel @ along)
    height = points[:, 2] - surface[2]  # <= 0 below the surface
    near = a <= jaw.pad_width_m / 2
    best = None
    for opening in np.linspace(hi, lo, 5):
        free = jaw.max_insertion_m + jaw.tip_clearance_m  # nothing seen under a finger: free
        for sgn in (-1.0, 1.0):
            sc = sgn * c
            under = near & (sc >= opening / 2) & (sc <= opening / 2 + jaw.finger_thickness_m)
            if under.any():
                free = min(free, -float(np.percentile(height[under], 100 - jaw.footprint_percentile)))
        insertion = float(min(free - jaw.tip_clearance_m, jaw.max_insertion_m))  # < 0: tips above the surface
        if best is None or insertion > best[1] + 1e-3:
            best = (float(opening), insertion)
    return best


def rank_by_jaw_depth(
    grasps: list[Grasp2D], depth_m: np.ndarray, K, T_world_cam, deep_enough_m: float = 0.02, **kw
) -> list[tuple[int, Grasp3D]]:
    """Candidate grasps of one target ordered by how deep the fingers can go beside it (the depth under the
    finger footprints, see ``grasp_to_world``; ``kw`` are its arguments): insertions beyond ``deep_enough_m``
    count as equal, and among equals the input order is kept (pass the detector's ranking, or the labels'
    candidates centre-most first). Candidates that raise GraspPoseError are left out. Returns
    [(index into ``grasps``, Grasp3D)], best first."""
    scored = []
    for i, g in enumerate(grasps):
        try:
            g3 = grasp_to_world(g, depth_m, K, T_world_cam, **kw)
        except GraspPoseError:
            continue
        scored.append((-round(min(g3.insertion_m, deep_enough_m), 3), len(scored), i, g3))
    scored.sort(key=lambda t: t[:2])
    return [(i, g3) for _, _, i, g3 in scored]


def footprint_world(mask: np.ndarray, depth_m: np.ndarray, K, T_world_cam, step: int = 2) -> np.ndarray:
    """(n, 3) world points of the mask pixels (every ``step``-th), each at its own depth (NaN depth skipped)."""
    ys, xs = np.nonzero(mask[::step, ::step])
    ys, xs = ys * step, xs * step
    z = depth_m[ys, xs].astype(float)
    ok = np.isfinite(z) & (z > 0)
    if not ok.any():
        return np.zeros((0, 3))
    uv1 = np.stack([xs[ok], ys[ok], np.ones(ok.sum())]).astype(float)
    p_cam = np.linalg.solve(np.asarray(K, float), uv1) * z[ok]
    T = np.asarray(T_world_cam, float)
    return (T[:3, :3] @ p_cam).T + T[:3, 3]


def pile_top_z(frame, tray_half, exclude_mask: np.ndarray | None = None, percentile: float = 99.5,
               step: int = 2, grow_px: int = 6) -> float | None:
    """The top of the pile (world z): the ``percentile`` of the depth's world heights over the tray's inner
    floor (``tray_half``, world x-y around the origin), without ``exclude_mask`` (the target, grown ``grow_px``
    for its side faces seen in perspective). A flatter path through the tray is judged against it
    (``MotionPlanner.fingers_clear``). None: no valid depth over the floor."""
    import cv2

    keep = np.ones(frame.depth_m.shape, bool)
    if exclude_mask is not None:
        grown = cv2.dilate(exclude_mask.astype(np.uint8), np.ones((2 * grow_px + 1,) * 2, np.uint8)) > 0
        keep &= ~grown
    pts = footprint_world(keep, frame.depth_m, frame.K, frame.T_world_cam, step=step)
    half = np.asarray(tray_half, float)
    pts = pts[np.all(np.abs(pts[:, :2]) <= half, axis=1)] if len(pts) else pts
    return float(np.percentile(pts[:, 2], percentile)) if len(pts) else None


def top_tilt_deg(mask: np.ndarray, depth_m: np.ndarray, K, T_world_cam, erode_px: int = 4) -> float | None:
    """Tilt of the drug's top from horizontal [deg]: a plane fit z = a x + b y + c to the world points of the
    mask's interior (eroded ``erode_px``, so the side faces seen in perspective drop out). About 0 for a box
    lying flat or a lying cylinder's top; a box leaning on a neighbour shows its lean. None: too few points."""
    import cv2

    inner = cv2.erode(mask.astype(np.uint8), np.ones((2 * erode_px + 1, 2 * erode_px + 1), np.uint8)) > 0
    pts = footprint_world(inner, depth_m, K, T_world_cam)
    if len(pts) < 10:
        return None
    A = np.c_[pts[:, :2] - pts[:, :2].mean(axis=0), np.ones(len(pts))]
    (a, b, _), *_ = np.linalg.lstsq(A, pts[:, 2], rcond=None)
    return float(np.degrees(np.arctan(np.hypot(a, b))))


def grasp_rectangle(g: Grasp2D, jaw_px: float | None = None) -> np.ndarray:
    """(5, 2) closed polyline of the grasp rectangle in pixels (length = width, height = jaw size)."""
    c = np.asarray(g.center_px, float)
    d = np.array([math.cos(g.angle_rad), math.sin(g.angle_rad)])
    n = np.array([-d[1], d[0]])
    a, b = g.width_px / 2, (jaw_px or g.jaw_size_px or g.width_px / 2) / 2
    pts = [c - a * d - b * n, c + a * d - b * n, c + a * d + b * n, c - a * d + b * n]
    return np.asarray(pts + pts[:1])


def finger_wall_contact(g3: Grasp3D, tray_size_m, clearance_m: float, finger_m: tuple[float, float]) -> str:
    """Why the open fingers of ``g3`` would touch a tray wall ("" if they do not): the finger footprints (pad
    width ``finger_m[0]`` along TCP x, thickness ``finger_m[1]`` along TCP y, at +-(opening + thickness) / 2)
    must keep ``clearance_m`` inside the inner walls of the tray (``tray_size_m``, centred at the world origin)."""
    T = g3.T_world_tcp
    x, y = T[:3, 0], T[:3, 1]
    w, t = finger_m
    half = np.array(tray_size_m, float) / 2 - clearance_m
    for side in (-1.0, 1.0):
        c = T[:3, 3] + side * y * (g3.opening_m + t) / 2
        for sx, sy in ((-1, -1), (-1, 1), (1, -1), (1, 1)):
            p = c + sx * x * w / 2 + sy * y * t / 2
            if abs(p[0]) > half[0] or abs(p[1]) > half[1]:
                return f"a finger would touch the tray wall (corner at ({p[0]:.3f}, {p[1]:.3f}) m)"
    return ""
