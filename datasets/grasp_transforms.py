"""Grasp-training augmentation (albumentations 2.0.8): rotation +-30 deg, scale 0.9-1.1, flips, colour
(REFERENCE.md "AFFGA-Net", Training). Crop jitter is applied by the dataset when it places the target.

The grasp rectangles go through the same geometric transform as keypoints: for each grasp its centre, both
jaw ends and one point on the jaw side. The transformed rectangle is re-derived from them (centre, closing
direction = end2 - end1, width = |end2 - end1|, jaw = 2 |side - centre|), so a rotation shifts the angle bins and
a flip mirrors them without any per-transform angle bookkeeping; the label maps are drawn afterwards.
Colour jitter touches only the target: pixels outside the (transformed) mask are reset to the fill value.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import albumentations as A
import cv2
import numpy as np

from datasets.grasp_maps import GraspLabel


@dataclass
class GraspAugConfig:
    rotate_deg: float = 30.0
    scale: tuple[float, float] = (0.9, 1.1)
    p_affine: float = 0.9
    fliplr: float = 0.5
    flipud: float = 0.5
    brightness: float = 0.2
    contrast: float = 0.2
    saturation: float = 0.2
    hue: float = 0.02
    p_colour: float = 0.8
    jitter_px: int = 16  # crop jitter: the crop centre moves by up to this many pixels


def build_grasp_augment(cfg: GraspAugConfig | dict | None = None, fill: int = 0) -> A.Compose:
    c = cfg if isinstance(cfg, GraspAugConfig) else GraspAugConfig(**(cfg or {}))
    return A.Compose(
        [
            A.Affine(
                rotate=(-c.rotate_deg, c.rotate_deg),
                scale=tuple(c.scale),
                keep_ratio=True,  # isotropic: an anisotropic scale would shear the grasp off the perpendicular
                border_mode=cv2.BORDER_CONSTANT,
                fill=fill,
                fill_mask=0,
                p=c.p_affine,
            ),
            A.HorizontalFlip(p=c.fliplr),
            A.VerticalFlip(p=c.flipud),
            A.ColorJitter(
                brightness=c.brightness, contrast=c.contrast, saturation=c.saturation, hue=c.hue, p=c.p_colour
            ),
        ],
        keypoint_params=A.KeypointParams(format="xy", remove_invisible=False),
        additional_targets={"depth": "mask", "keep": "mask"},
    )


def grasp_keypoints(grasps: list[GraspLabel]) -> np.ndarray:
    """(4 G, 2): per grasp its centre, both jaw ends and a point on the jaw side."""
    pts = []
    for g in grasps:
        d = np.array([math.cos(g.angle), math.sin(g.angle)])
        n = np.array([-d[1], d[0]])
        c = np.array([g.cx, g.cy])
        pts += [c, c - d * g.width / 2, c + d * g.width / 2, c + n * g.jaw / 2]
    return np.array(pts, np.float32).reshape(-1, 2)


def grasps_from_keypoints(kps: np.ndarray, grasps: list[GraspLabel]) -> list[GraspLabel]:
    """Re-derive the rectangles from their transformed keypoints (modes are kept)."""
    out = []
    kps = np.asarray(kps, np.float64).reshape(-1, 4, 2)
    for (c, e1, e2, side), g in zip(kps, grasps):
        d = e2 - e1
        width = float(np.hypot(*d))
        angle = math.atan2(d[1], d[0])
        if g.mode != "one_way":
            angle %= math.pi
        else:
            angle %= 2 * math.pi
        out.append(GraspLabel(float(c[0]), float(c[1]), angle, width, 2 * float(np.hypot(*(side - c))), g.mode))
    return out


def apply_grasp_augment(
    aug: A.Compose,
    image: np.ndarray,
    mask: np.ndarray,
    grasps: list[GraspLabel],
    depth: np.ndarray | None = None,
    fill: int = 0,
    keep: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, list[GraspLabel], np.ndarray | None]:
    """Augment one canvas; grasps whose centre leaves it are dropped. Returns image, mask, grasps, depth.
    Pixels outside ``keep`` (default: the target mask; the context form passes its kept region) become ``fill``
    again after the warp."""
    kw = {"image": image, "mask": mask.astype(np.uint8), "keypoints": grasp_keypoints(grasps)}
    if depth is not None:
        kw["depth"] = np.nan_to_num(depth, nan=0.0).astype(np.float32)
    if keep is not None:
        kw["keep"] = keep.astype(np.uint8)
    r = aug(**kw)
    m = r["mask"].astype(bool)
    k = r["keep"].astype(bool) if keep is not None else m
    img = r["image"]
    img[~k] = fill
    new = grasps_from_keypoints(np.asarray(r["keypoints"])[:, :2], grasps) if grasps else []
    h, w = m.shape
    new = [g for g in new if 0 <= g.cx < w and 0 <= g.cy < h]
    d = None
    if depth is not None:
        d = r["depth"].astype(np.float32)
        d[(~k) | (d <= 0)] = np.nan
    return img, m, new, d
