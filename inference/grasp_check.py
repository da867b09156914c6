"""The depth check of grasp candidates: which of the grasp network's top-k candidates the fingers can reach.

The paper's isolated-target crop deletes the neighbours, so the grasp network cannot see whether a finger
would land on one: of the shipped net's wrong top-1 grasps on the test split, most were right in place and
angle but ruled out by the labels' finger-footprint test (``report=grasp``, "wrong top-1 grasps"). The depth
camera sees the neighbours. This module runs that same test on the captured depth and lets the first
candidate that passes it go first (``order_by_finger_clearance``); the network's score order is kept among
the free ones. When every candidate is blocked, the first ``slide_candidates`` are slid along their jaws
(perpendicular to the closing line, ``slide_px``, staying on the mask) and the first free slide goes first:
on a lying cylinder the network's peaks often crowd one blocked stretch of it. The blocked candidates follow,
the one with the most room for the fingers first (``blocked_order``).

The test (``finger_block``), the one ``sim_datagen.grasps.image_grasps`` labels ``collision_free`` with
(grasp labels version 2: both leave the target's own pixels out), on what the camera gives:

- the jaws sit on the middle of the target mask's chord along the closing line (the network's width is a
  few pixels off; the chord is the object's extent as seen);
- each finger footprint (``finger_thickness_m`` along the closing line x ``jaw_size_m`` across it) lies
  ``finger_clearance_m`` beyond the chord's end;
- the grasp depth z is the robust depth at the grasp centre over the target mask;
- blocked when any valid depth pixel in a footprint, the target's own pixels left out (its side faces seen in
  perspective), is nearer than the finger tips, ``insertion_m - depth_tolerance_m`` below z. Any pixel, as the
  labels count it: a percentile lets a neighbour's edge one pixel into the footprint through, and the labels
  call that blocked.

Not a paper contribution: the paper's Table 3 measures the network alone (``report=grasp`` keeps that row;
``report.depth_check.enabled=true`` adds this one beside it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from .grasp_pose import Grasp2D, GraspPoseError, robust_depth
from .oracle_grasps import _rect


@dataclass
class FingerCheck:
    """The finger footprint of the labels (``conf/datagen.yaml`` ``grasps``) and how many candidates to draw."""

    finger_clearance_m: float = 0.0025  # gap between each open finger and the object
    finger_thickness_m: float = 0.01  # footprint along the closing line
    jaw_size_m: float = 0.02  # footprint across it
    insertion_m: float = 0.015  # finger tips this far below the grasp depth
    depth_tolerance_m: float = 0.003
    depth_radius_px: float = 6.0  # robust grasp depth: median of the mask's depth within this radius
    chord_gap_px: int = 3  # the chord ends after this many pixels off the mask
    # the candidates drawn from the network's confidence map (decoding overrides for the top-k)
    top_k: int = 10
    min_distance: int = 5
    threshold: float = 0.05
    # when all are blocked: slide the first candidates along their jaws by these offsets [px] (() = off), then
    # order the blocked ones by room for the fingers ("clearance") or keep the network's order ("score")
    slide_px: tuple = (4, 8, 12)
    slide_candidates: int = 5
    blocked_order: str = "clearance"
    # > 0: among the free candidates, those with at least this much room under the finger tips go first (the
    # network's order kept within each group); 0 = the network's order among all free ones
    min_room_m: float = 0.0

    @classmethod
    def from_config(cls, cfg) -> FingerCheck | None:
        """A ``depth_check`` config block (``enabled`` and any field of the check, e.g. ``top_k`` or
        ``finger_thickness_m``) -> the check, or None when it is off."""
        from datasets.errors import ConfigError

        cfg = dict(cfg or {})
        if not cfg.pop("enabled", False):
            return None
        fields = cls.__dataclass_fields__
        bad = sorted(set(cfg) - set(fields))
        if bad:
            raise ConfigError(f"depth_check: unknown key(s) {bad}; known: enabled, {', '.join(fields)}")
        check = cls(**{k: type(getattr(cls, k))(v) for k, v in cfg.items()})
        if check.blocked_order not in ("clearance", "score"):
            raise ConfigError(f"depth_check.blocked_order={check.blocked_order!r}; known: clearance, score")
        return check

    @property
    def decode_overrides(self) -> dict:
        """The detector's decoding settings that draw the wider top-k."""
        return {"min_distance": self.min_distance, "threshold": self.threshold}


def chord_px(mask: np.ndarray, c_px, d, max_px: float = 200.0, gap_px: int = 3) -> tuple[float, float]:
    """(back, forward): how far [px] the mask reaches from ``c_px`` along -d and +d (gaps up to ``gap_px``
    bridged)."""
    h, w = mask.shape
    ends = []
    for s in (-1.0, 1.0):
        last, t = 0.0, 0.0
        while t < max_px:
            x, y = int(round(c_px[0] + s * d[0] * t)), int(round(c_px[1] + s * d[1] * t))
            if not (0 <= x < w and 0 <= y < h):
                break
            if mask[y, x]:
                last = t
            elif t - last > gap_px:
                break
            t += 1.0
        ends.append(last)
    return ends[0], ends[1]


def _footprint(c, d, along: float, across: float, shape) -> np.ndarray:
    out = np.zeros(shape, np.uint8)
    cv2.fillConvexPoly(out, _rect(c, d, along, across), 1)
    return out.astype(bool)


def finger_clearance(
    g: Grasp2D, mask: np.ndarray, depth_m: np.ndarray, K, check: FingerCheck | None = None
) -> tuple[float, str]:
    """(room, why) for pixel grasp ``g`` on the target ``mask``: ``room`` [m] is how far the nearest thing seen in
    either finger footprint lies below the finger tips (negative: above them; inf: nothing seen; -inf: the grasp
    cannot be placed), ``why`` the reason a finger would hit it ("" when both footprints are free).
    ``depth_m``: (H, W) metres, NaN or 0 = no reading (skipped)."""
    check = check or FingerCheck()
    u, v = (float(x) for x in g.center_px)
    h, w = mask.shape
    if not (0 <= u < w and 0 <= v < h) or not all(map(math.isfinite, (g.angle_rad, g.width_px))):
        return -math.inf, f"grasp centre ({u:.0f}, {v:.0f}) is off the {w}x{h} image"
    try:
        z = robust_depth(depth_m, u, v, mask, check.depth_radius_px)
    except GraspPoseError as err:
        return -math.inf, str(err)
    fx = float(np.asarray(K)[0, 0])
    d = np.array([math.cos(g.angle_rad), math.sin(g.angle_rad)])
    back, fwd = chord_px(mask, (u, v), d, max_px=2 * g.width_px + 10, gap_px=check.chord_gap_px)
    centre = np.array([u, v]) + d * (fwd - back) / 2
    half = (back + fwd) / 2 + (check.finger_clearance_m + check.finger_thickness_m / 2) * fx / z
    tip = z + check.insertion_m - check.depth_tolerance_m
    thick, across = max(2.0, check.finger_thickness_m * fx / z), check.jaw_size_m * fx / z
    room, why = math.inf, ""
    for side, s in (("one", -1.0), ("the other", 1.0)):
        p = centre + s * d * half
        if not (0 <= p[0] < w and 0 <= p[1] < h):
            return -math.inf, f"{side} finger would be off the image at ({p[0]:.0f}, {p[1]:.0f})"
        seen = depth_m[_footprint(p, d, thick, across, mask.shape) & ~mask]
        seen = seen[np.isfinite(seen) & (seen > 0)]
        if not seen.size:
            continue
        room = min(room, float(seen.min()) - tip)
        if float(seen.min()) < tip and not why:
            why = (f"{side} finger's footprint at ({p[0]:.0f}, {p[1]:.0f}) sees something "
                   f"{1000 * (z - float(seen.min())):.0f} mm above the grasp point, above the finger tips")  # fmt: skip
    return room, why


def finger_block(
    g: Grasp2D, mask: np.ndarray, depth_m: np.ndarray, K, check: FingerCheck | None = None
) -> str:
    """Why a finger of pixel grasp ``g`` on the target ``mask`` would hit something the camera sees ("" when
    both footprints are free; ``finger_clearance``)."""
    return finger_clearance(g, mask, depth_m, K, check)[1]


def _along_jaws(g: Grasp2D) -> np.ndarray:
    """The unit vector along the jaws (perpendicular to the closing line), in pixels."""
    return np.array([-math.sin(g.angle_rad), math.cos(g.angle_rad)])


def _slid(g: Grasp2D, mask: np.ndarray, off_px: float) -> Grasp2D | None:
    """``g`` moved ``off_px`` along its jaws; None when its centre leaves ``mask``."""
    u, v = np.asarray(g.center_px, float) + off_px * _along_jaws(g)
    h, w = mask.shape
    if not (0 <= round(u) < w and 0 <= round(v) < h and mask[int(round(v)), int(round(u))]):
        return None
    return Grasp2D((float(u), float(v)), g.angle_rad, g.width_px, g.score, g.jaw_size_px)


def slides(g: Grasp2D, mask: np.ndarray, offsets_px) -> list[Grasp2D]:
    """``g`` moved along its jaws (perpendicular to the closing line) by each offset, nearest first, both ways;
    only those whose centre stays on ``mask``."""
    offsets = sorted({s * abs(float(o)) for o in offsets_px for s in (1.0, -1.0)}, key=lambda o: (abs(o), -o))
    return [m for m in (_slid(g, mask, off) for off in offsets) if m is not None]


def order_by_finger_clearance(
    grasps: list[Grasp2D], mask: np.ndarray, depth_m: np.ndarray, K, check: FingerCheck | None = None
) -> tuple[list[Grasp2D], list[str]]:
    """(grasps, reasons): the candidates with both finger footprints free first, in the input (network score)
    order; when none is free, the first free slide of the first ``check.slide_candidates`` (module docstring);
    then the blocked ones, by room for the fingers (``check.blocked_order``). ``reasons[i]`` is ``finger_block``
    of the i-th returned grasp."""
    check = check or FingerCheck()
    tested = [finger_clearance(g, mask, depth_m, K, check) for g in grasps]
    free = [i for i, (_, why) in enumerate(tested) if not why]
    if check.min_room_m > 0:  # stable: the roomy ones first, each group in the network's order
        free.sort(key=lambda i: tested[i][0] < check.min_room_m)
    blocked = [i for i, (_, why) in enumerate(tested) if why]
    if check.blocked_order == "clearance":
        blocked.sort(key=lambda i: -tested[i][0])  # stable: equal room keeps the network order
    out = [grasps[i] for i in free + blocked]
    why = [tested[i][1] for i in free + blocked]
    if not free and check.slide_px:
        for g in grasps[: check.slide_candidates]:
            moved = next(
                (m for m in slides(g, mask, check.slide_px) if not finger_block(m, mask, depth_m, K, check)),
                None,
            )
            if moved is not None:
                return [moved, *out], ["", *why]
    return out, why


def slide_to_centre(g: Grasp2D, mask: np.ndarray, min_px: float = 4.0) -> Grasp2D | None:
    """``g`` slid along its jaws (perpendicular to the closing line, i.e. along the drug's body) to the point
    nearest the mask's centroid; None when that is less than ``min_px`` away or off the mask. Not in the paper
    (``grasp.centre_slide``): the network's best peaks lie at about half a drug's half-length from its centre,
    and the pads of a grip there let a drug that is leaning on a neighbour turn out of the jaws. Stop 37's
    forensics of the failed piles of 50 learned episodes (``Attempt.truth``): on drugs tilted more than 17 deg
    across the jaws, 16 of 33 grips beyond 45 % of the half-length failed, 1 of 11 within 25 %."""
    ys, xs = np.nonzero(mask)
    if not len(xs):
        return None
    off = float((np.array([xs.mean(), ys.mean()]) - np.asarray(g.center_px, float)) @ _along_jaws(g))
    return _slid(g, mask, off) if abs(off) >= min_px else None


def with_centre_slide(grasps: list[Grasp2D], mask: np.ndarray, depth_m: np.ndarray, K) -> list[Grasp2D]:
    """``grasps`` with the first one slid to the mask's centre (``slide_to_centre``) put in front, where both
    its finger footprints are free in the depth (``finger_block``); else ``grasps`` as they are."""
    slid = slide_to_centre(grasps[0], mask) if grasps else None
    if slid is None or finger_block(slid, mask, depth_m, K):
        return list(grasps)
    return [slid, *grasps]
