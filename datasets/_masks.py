"""Pixel masks for LabelMe shapes, and back.

Rasterisation follows labelme 6.3.1's ``labelme.utils.shape_to_mask`` exactly (same PIL ImageDraw calls with
``outline=1, fill=1``; PIL puts pixel centres on integer coordinates), so a mask read here equals the one
labelme's ``shapes_to_label`` paints. The reverse direction (mask -> polygons) uses OpenCV contours and checks
that each polygon rasterises back to its pixels; where it cannot (holes, one-pixel-wide parts) the part is
written as a labelme ``mask`` shape instead, so a round trip is exact.
"""

from __future__ import annotations

import base64
import io
import math

import cv2
import numpy as np
import PIL.Image
import PIL.ImageDraw

AREA_SHAPES = ("polygon", "rectangle", "circle", "oriented_rectangle")


def polygon_area(points: np.ndarray) -> float:
    """Shoelace area of a closed polygon, points (K,2)."""
    x, y = points[:, 0], points[:, 1]
    return 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))


def shape_area(shape_type: str, points: np.ndarray) -> float:
    """Geometric area of an area shape, in px^2 (0 means degenerate)."""
    if shape_type in ("polygon", "oriented_rectangle"):
        return polygon_area(points) if len(points) >= 3 else 0.0
    if shape_type == "rectangle":
        (x0, y0), (x1, y1) = points
        return abs(float(x1 - x0) * float(y1 - y0))
    if shape_type == "circle":
        (cx, cy), (px, py) = points
        return math.pi * ((cx - px) ** 2 + (cy - py) ** 2)
    raise ValueError(f"not an area shape: {shape_type!r}")


def shape_extent(shape_type: str, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(min xy, max xy) of the region an area shape covers (a circle reaches centre +- radius)."""
    if shape_type == "circle":
        r = float(np.hypot(*(points[1] - points[0])))
        return points[0] - r, points[0] + r
    return points.min(axis=0), points.max(axis=0)


def rasterise(shape_type: str, points: np.ndarray, height: int, width: int) -> np.ndarray:
    """(H,W) bool mask of one polygon / rectangle / circle / oriented_rectangle, as labelme draws it.

    Points outside the image are fine: PIL clips the drawn region to the frame.
    """
    canvas = PIL.Image.new("L", (width, height), 0)
    draw = PIL.ImageDraw.Draw(canvas)
    xy = [(float(x), float(y)) for x, y in points]
    if shape_type == "circle":
        (cx, cy), (px, py) = xy
        r = math.hypot(cx - px, cy - py)
        draw.ellipse(((cx - r, cy - r), (cx + r, cy + r)), outline=1, fill=1)
    elif shape_type == "rectangle":
        (x0, y0), (x1, y1) = xy
        draw.rectangle(((min(x0, x1), min(y0, y1)), (max(x0, x1), max(y0, y1))), outline=1, fill=1)
    elif shape_type in ("polygon", "oriented_rectangle"):
        draw.polygon(xy, outline=1, fill=1)
    else:
        raise ValueError(f"cannot rasterise shape_type {shape_type!r}")
    return np.asarray(canvas, dtype=bool)


def decode_mask_png(b64: str) -> np.ndarray:
    """A labelme ``mask`` shape's base64 PNG -> (h,w) bool. Raises ValueError/OSError if unreadable."""
    with PIL.Image.open(io.BytesIO(base64.b64decode(b64, validate=True))) as im:
        arr = np.asarray(im)
    if arr.ndim != 2:
        raise ValueError(f"the mask PNG has shape {arr.shape}; labelme writes a single-channel 0/1 PNG")
    return arr.astype(bool)


def encode_mask_png(mask: np.ndarray) -> str:
    """(h,w) bool -> base64 PNG of 0/1 uint8, as labelme writes it."""
    buf = io.BytesIO()
    PIL.Image.fromarray(mask.astype(np.uint8)).save(buf, format="PNG")
    return base64.b64encode(buf.getvalue()).decode("ascii")


def masks_to_boxes(masks: np.ndarray) -> np.ndarray:
    """(N,H,W) bool -> (N,4) float32 xyxy tight boxes; x1,y1 inclusive, x2,y2 exclusive (max index + 1).

    So x2 - x1 is the mask's pixel width, as in COCO's bbox and labelme's ``masks_to_bboxes``. Empty -> zeros.
    """
    boxes = np.zeros((len(masks), 4), dtype=np.float32)
    for i, mask in enumerate(masks):
        cols, rows = np.flatnonzero(mask.any(axis=0)), np.flatnonzero(mask.any(axis=1))
        if len(cols):
            boxes[i] = (cols[0], rows[0], cols[-1] + 1, rows[-1] + 1)
    return boxes


def mask_to_shapes(mask: np.ndarray, label: str, group_id: int | None, exact: bool = True) -> list[dict]:
    """One instance mask (H,W) bool -> labelme shape dicts, one polygon per connected part.

    With ``exact`` a part whose polygon does not rasterise back to exactly its pixels (a hole, a one-pixel
    line, a single pixel) is written as a labelme ``mask`` shape instead (2-point inclusive box + PNG), so
    reading the shapes back gives the same mask. Without it such parts become polygons anyway, or are left
    out when they have fewer than 3 contour points.
    """
    h, w = mask.shape
    n, parts = cv2.connectedComponents(mask.astype(np.uint8), connectivity=8)
    shapes = []
    for k in range(1, n):
        part = parts == k
        contours, _ = cv2.findContours(part.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        points = max(contours, key=len).reshape(-1, 2).astype(float)
        good = len(points) >= 3 and polygon_area(points) > 0
        if good and (not exact or np.array_equal(rasterise("polygon", points, h, w), part)):
            shapes.append(_shape(label, group_id, "polygon", points.tolist()))
        elif exact:
            ys, xs = np.nonzero(part)
            x1, y1, x2, y2 = xs.min(), ys.min(), xs.max(), ys.max()
            crop = part[y1 : y2 + 1, x1 : x2 + 1]
            shape = _shape(label, group_id, "mask", [[float(x1), float(y1)], [float(x2), float(y2)]])
            shape["mask"] = encode_mask_png(crop)
            shapes.append(shape)
        elif len(points) >= 3:
            shapes.append(_shape(label, group_id, "polygon", points.tolist()))
    return shapes


def _shape(label: str, group_id: int | None, shape_type: str, points: list) -> dict:
    return {
        "label": label,
        "points": points,
        "group_id": group_id,
        "description": "",
        "shape_type": shape_type,
        "flags": {},
        "mask": None,
    }
