"""The grasp network's input forms and its normalisation (pure numpy + OpenCV, no torch: ``inference`` uses it).

- **Isolated target** (the paper's multi-stage form, "Multi-Stage Grasping Network Framework"): a ``size`` x
  ``size`` crop of the frame centred on the target's mask box, every pixel outside the target's mask set to
  ``fill``, padded with ``fill`` where the crop leaves the image. Crop pixel (x, y) <-> frame pixel
  (x + offset_x, y + offset_y).
- **Target in context** (``context_px`` > 0; ours, not the paper's): the same crop, but the pixels within
  ``context_px`` of the target's mask box keep their values (the neighbours that may block a finger) and only
  those beyond are ``fill``; the target's mask goes to the network as an extra channel, so it still knows which
  drug is the target. The masked crop hides exactly what decides whether a grasp is collision-free.
- **Full scene** (letterboxed): the frame resized so its longer side is ``size`` and padded to a square;
  frame pixel = (letterbox pixel - pad) / scale.

``network_input`` turns either into the float32 (C, H, W) tensor the network takes: RGB / 255 minus the image's
mean (AFFGA-Net's normalisation, REFERENCE.md "AFFGA-Net", Input), plus an optional depth channel and, in the
context form, the target-mask channel.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

# depth channel: metres relative to the median valid depth of the input (the target's in the masked crop, the
# target and its context in the context form, the scene's in the full-scene form), clipped to +-0.1
DEPTH_CLIP_M = 0.1


class NoGraspableRegionError(ValueError):
    """The target cannot be given to the grasp network (empty mask, touching the border, ...)."""


@dataclass
class NoGraspableRegion:
    """A "nothing to grasp here" result, returned instead of grasps (never raised)."""

    reason: str

    def __bool__(self) -> bool:  # so ``if not result:`` reads naturally
        return False

    def __len__(self) -> int:
        return 0


@dataclass
class CropResult:
    image: np.ndarray  # (size, size, 3) uint8, fill outside the target mask (or outside its context box)
    depth: np.ndarray | None  # (size, size) float32 metres, NaN where the image is fill
    offset_xy: tuple[int, int]  # frame pixel = crop pixel + offset
    mask: np.ndarray  # (size, size) bool, the target's mask in the crop
    kept: np.ndarray | None = None  # (size, size) bool, the pixels taken from the frame (the rest is fill)


def target_problem(mask: np.ndarray, border_px: int = 1) -> str | None:
    """Why ``mask`` is no graspable region (None when it is fine): empty, or touching the image border."""
    mask = np.asarray(mask, bool)
    if mask.ndim != 2:
        return f"target mask must be (H, W), got shape {mask.shape}"
    if not mask.any():
        return "empty target mask"
    h, w = mask.shape
    b = max(int(border_px), 1)
    if mask[:b].any() or mask[h - b :].any() or mask[:, :b].any() or mask[:, w - b :].any():
        return "target touches the image border (it may be cut off); no graspable region"
    return None


def mask_center(mask: np.ndarray) -> tuple[int, int]:
    """Centre (x, y) of the mask's bounding box, in whole pixels."""
    ys, xs = np.nonzero(mask)
    return int(round((xs.min() + xs.max()) / 2)), int(round((ys.min() + ys.max()) / 2))


def _paste(src: np.ndarray, ox: int, oy: int, size: int, fill) -> np.ndarray:
    """The size x size window of ``src`` whose top-left is frame pixel (ox, oy), ``fill`` outside ``src``."""
    h, w = src.shape[:2]
    out = np.full((size, size, *src.shape[2:]), fill, dtype=src.dtype)
    x0, y0, x1, y1 = max(ox, 0), max(oy, 0), min(ox + size, w), min(oy + size, h)
    if x1 > x0 and y1 > y0:
        out[y0 - oy : y1 - oy, x0 - ox : x1 - ox] = src[y0:y1, x0:x1]
    return out


def context_region(mask: np.ndarray, context_px: int) -> np.ndarray:
    """(H, W) bool: the target's mask box grown by ``context_px`` on every side (the pixels the context form
    keeps); the mask itself when ``context_px`` is 0 (the paper's form)."""
    mask = np.asarray(mask, bool)
    if context_px <= 0:
        return mask
    ys, xs = np.nonzero(mask)
    keep = np.zeros_like(mask)
    keep[
        max(ys.min() - context_px, 0) : ys.max() + context_px + 1,
        max(xs.min() - context_px, 0) : xs.max() + context_px + 1,
    ] = True
    return keep


def isolate_target(
    rgb: np.ndarray,
    mask: np.ndarray,
    size: int = 320,
    fill: int = 0,
    depth: np.ndarray | None = None,
    center: tuple[float, float] | None = None,
    context_px: int = 0,
) -> CropResult:
    """The paper's multi-stage input: a ``size`` x ``size`` crop centred on the target (``center`` or the centre of
    the mask's box), pixels outside ``mask`` set to ``fill`` -- or, with ``context_px`` > 0, only the pixels
    beyond ``context_region``. Raises ``NoGraspableRegionError`` on an empty mask."""
    mask = np.asarray(mask, bool)
    if rgb.shape[:2] != mask.shape:
        raise NoGraspableRegionError(f"mask shape {mask.shape} does not match the image {rgb.shape[:2]}")
    if not mask.any():
        raise NoGraspableRegionError("empty target mask")
    cx, cy = mask_center(mask) if center is None else (int(round(center[0])), int(round(center[1])))
    ox, oy = cx - size // 2, cy - size // 2
    m = _paste(mask, ox, oy, size, False)
    keep = _paste(context_region(mask, int(context_px)), ox, oy, size, False)
    img = _paste(np.ascontiguousarray(rgb), ox, oy, size, fill)
    img[~keep] = fill
    d = None
    if depth is not None:
        d = _paste(np.asarray(depth, np.float32), ox, oy, size, np.nan)
        d[~keep] = np.nan
    return CropResult(image=img, depth=d, offset_xy=(ox, oy), mask=m, kept=keep)


def letterbox_scene(
    rgb: np.ndarray, size: int = 320, depth: np.ndarray | None = None, fill: int = 0
) -> tuple[np.ndarray, float, tuple[int, int]] | tuple[np.ndarray, float, tuple[int, int], np.ndarray]:
    """The full-scene form: longer side resized to ``size``, centred on a ``fill`` square.

    Returns ``(image, scale, (pad_x, pad_y))`` (and the letterboxed depth, NaN in the padding, when ``depth`` is
    given); frame pixel = (letterbox pixel - pad) / scale."""
    h, w = rgb.shape[:2]
    scale = size / max(h, w)
    nw, nh = int(round(w * scale)), int(round(h * scale))
    px, py = (size - nw) // 2, (size - nh) // 2
    out = np.full((size, size, 3), fill, np.uint8)
    out[py : py + nh, px : px + nw] = cv2.resize(rgb, (nw, nh), interpolation=cv2.INTER_AREA)
    if depth is None:
        return out, scale, (px, py)
    d = np.full((size, size), np.nan, np.float32)
    d[py : py + nh, px : px + nw] = cv2.resize(np.asarray(depth, np.float32), (nw, nh), interpolation=cv2.INTER_NEAREST)
    return out, scale, (px, py), d


def network_input(
    image: np.ndarray, depth: np.ndarray | None = None, mask: np.ndarray | None = None
) -> np.ndarray:
    """(H, W, 3) uint8 RGB [+ (H, W) depth in metres, NaN = invalid] [+ (H, W) target mask] -> (C, H, W) float32.

    RGB: pixel / 255 minus the image's mean (one scalar, AFFGA-Net). Depth (C = 4): metres minus the median of
    the valid depth, clipped to +-DEPTH_CLIP_M and divided by it; invalid pixels 0. Mask (the context form's last
    channel): 1 on the target, 0 elsewhere."""
    x = image.astype(np.float32) / 255.0
    x -= x.mean()
    chans = [x.transpose(2, 0, 1)]
    if depth is not None:
        d = np.asarray(depth, np.float32)
        valid = np.isfinite(d) & (d > 0)
        z = np.zeros_like(d)
        if valid.any():
            z[valid] = np.clip(d[valid] - np.median(d[valid]), -DEPTH_CLIP_M, DEPTH_CLIP_M) / DEPTH_CLIP_M
        chans.append(z[None])
    if mask is not None:
        chans.append(np.asarray(mask, np.float32)[None])
    return np.ascontiguousarray(np.concatenate(chans, 0))
