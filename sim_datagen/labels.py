"""Label and sensor-image helpers: LabelMe polygons from masks, the D435-like depth noise model, and the
degraded low-resolution copy used to train super-resolution."""

from __future__ import annotations

import cv2
import numpy as np


def polygons_from_mask(
    mask: np.ndarray, min_part_px: int = 30, simplify_px: float = 1.0
) -> list[list[list[float]]]:
    """One polygon per visible connected part (OpenCV contours, Douglas-Peucker simplified); tiny parts skipped."""
    rows, cols = np.flatnonzero(mask.any(1)), np.flatnonzero(mask.any(0))
    if not len(rows):
        return []
    y0, x0 = int(rows[0]), int(cols[0])
    m = mask[y0 : rows[-1] + 1, x0 : cols[-1] + 1].astype(np.uint8)
    n, cc, stats, _ = cv2.connectedComponentsWithStats(m, connectivity=8)
    polys = []
    for i in range(1, n):
        if stats[i, cv2.CC_STAT_AREA] < min_part_px:
            continue
        part = (cc == i).astype(np.uint8)
        contours, _ = cv2.findContours(part, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE, offset=(x0, y0))
        c = max(contours, key=cv2.contourArea)
        c = cv2.approxPolyDP(c, simplify_px, True) if simplify_px > 0 else c
        if len(c) < 3:
            continue
        polys.append([[float(x), float(y)] for x, y in c[:, 0, :]])
    return polys


def labelme_doc(shapes: list[dict], width: int, height: int, version: str) -> dict:
    return {
        "version": version,
        "flags": {},
        "shapes": shapes,
        "imagePath": "rgb.png",
        "imageData": None,
        "imageHeight": int(height),
        "imageWidth": int(width),
    }


def depth_to_mm(depth_m: np.ndarray, cfg, rng: np.random.Generator) -> np.ndarray:
    """Metric depth -> uint16 millimetres, optionally with a D435-like noise model:
    axial noise growing with z^2 (stereo disparity error), spatially correlated on a coarse grid,
    and invalid (0) pixels at depth edges and in random small holes."""
    z = depth_m.astype(np.float32)
    if cfg.enabled:
        h, w = z.shape
        coarse = rng.standard_normal((h // 8 + 1, w // 8 + 1), dtype=np.float32)
        noise = 0.7 * cv2.resize(coarse, (w, h), interpolation=cv2.INTER_LINEAR)
        noise += 0.5 * rng.standard_normal(z.shape, dtype=np.float32)
        z = z + np.float32(cfg.sigma_m_at_1m) * z * z * noise
        grad = cv2.morphologyEx(depth_m.astype(np.float32), cv2.MORPH_GRADIENT, np.ones((3, 3), np.uint8))
        u = rng.random(z.shape, dtype=np.float32)
        drop = ((grad > cfg.edge_threshold_m) & (u < cfg.edge_dropout)) | (u > 1.0 - cfg.hole_rate)
        z[drop] = 0.0
    mm = np.rint(z * 1000.0)
    mm[(mm < 0) | (mm > 65535)] = 0
    return mm.astype(np.uint16)


def degrade_lr(rgb: np.ndarray, cfg, rng: np.random.Generator) -> np.ndarray:
    """Blur + downscale + noise: the low-resolution copy (default 320x240) for super-resolution training."""
    h, w = rgb.shape[:2]
    out = rgb
    sigma = rng.uniform(*cfg.blur_sigma)
    if sigma > 0:
        out = cv2.GaussianBlur(out, (0, 0), sigma)
    out = cv2.resize(out, (int(w * cfg.scale), int(h * cfg.scale)), interpolation=cv2.INTER_AREA)
    std = rng.uniform(*cfg.noise_std)
    if std > 0:
        out = np.clip(out + rng.normal(0.0, std, out.shape), 0, 255).astype(np.uint8)
    return out
