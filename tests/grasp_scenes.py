"""Tiny hand-made grasp scenes in the generator's layout (rgb.png, depth.png, meta.json, LabelMe JSON, splits)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import cv2
import numpy as np

from datasets.grasp_maps import rect_corners
from datasets.labelme import masks_to_labelme_shapes, write_labelme


def box_grasps(cx, cy, length, width, axis_angle, positive=True, mode="symmetric") -> list[dict]:
    """Three symmetric candidates along the box axis, the jaws closing across it (meta.json schema)."""
    close = (axis_angle + math.pi / 2) % math.pi
    out = []
    for t in (-0.25, 0.0, 0.25):
        c = (cx + math.cos(axis_angle) * t * length, cy + math.sin(axis_angle) * t * length)
        out.append({"center_px": list(c), "angle_rad": close, "width_px": float(width), "width_m": 0.03,
                    "jaw_size_px": 8.0, "jaw_size_m": 0.02, "mode": mode, "depth_m": 0.6,
                    "collision_free": positive, "on_top": positive})  # fmt: skip
    return out


def make_grasp_scenes(root: Path, n: int = 6, h: int = 120, w: int = 160, seed: int = 0) -> Path:
    """``n`` scenes of two boxes each; instance 2 of scene 0 has no positive grasp, scene 1 has none at all."""
    rng = np.random.default_rng(seed)
    root.mkdir(parents=True, exist_ok=True)
    ids = []
    for s in range(n):
        sid = f"scene_{s:06d}"
        d = root / sid
        d.mkdir(parents=True, exist_ok=True)
        img = np.full((h, w, 3), 90, np.uint8)
        depth = np.full((h, w), 600, np.uint16)
        masks, instances = [], []
        for k, (cx, cy) in enumerate(((45.0, 60.0), (112.0, 62.0))):
            ang = float(rng.uniform(0, math.pi))
            length, width = 46.0, 16.0
            m = np.zeros((h, w), np.uint8)
            cv2.fillConvexPoly(m, np.round(rect_corners(cx, cy, ang, length, width)).astype(np.int32), 1)
            colour = tuple(int(v) for v in rng.integers(120, 255, 3))
            img[m > 0] = colour
            depth[m > 0] = 570
            positive = not (s == 1 or (s == 0 and k == 1))
            masks.append(m.astype(bool))
            instances.append({"group_id": k + 1, "class": "Ban", "class_id": 4, "on_top": True, "completeness": 1.0,
                              "bbox_xyxy": [0, 0, 1, 1], "grasps": box_grasps(cx, cy, length, width, ang, positive)})  # fmt: skip
        cv2.imwrite(str(d / "rgb.png"), cv2.cvtColor(img, cv2.COLOR_RGB2BGR))
        cv2.imwrite(str(d / "depth.png"), depth)
        meta = {"scene_id": sid, "width": w, "height": h, "instances": instances,
                "camera": {"K": [[150.0, 0, w / 2], [0, 150.0, h / 2], [0, 0, 1]], "T_world_cam": np.eye(4).tolist()}}  # fmt: skip
        (d / "meta.json").write_text(json.dumps(meta))
        shapes = masks_to_labelme_shapes(np.stack(masks), ["Ban", "Ban"], [1, 2])
        write_labelme(d / f"{sid}.json", shapes, d / "rgb.png", h, w)
        ids.append(sid)
    (root / "splits").mkdir(exist_ok=True)
    cut = max(n - 2, 1)
    (root / "splits" / "train.txt").write_text("\n".join(ids[:cut]) + "\n")
    (root / "splits" / "val.txt").write_text("\n".join(ids[cut:]) + "\n")
    (root / "splits" / "test.txt").write_text("\n".join(ids[cut:]) + "\n")
    return root
