"""Pictures of a generated data set, read back from disk (so they show what was written):
a contact-sheet PNG (rgb with instance masks, labels and grasp candidates drawn) and a rerun recording
(rgb, depth, instance masks as a SegmentationImage with an AnnotationContext, grasps as LineStrips2D)."""

from __future__ import annotations

import colorsys
import math
import os
from pathlib import Path

import cv2
import numpy as np

from sim_datagen.catalog import DrugSpec

THUMB_W = 320


def _palette(n: int) -> list[tuple[int, int, int]]:
    return [
        tuple(int(255 * c) for c in colorsys.hsv_to_rgb((i * 0.618034) % 1.0, 0.85, 1.0))
        for i in range(n + 1)
    ]


def load_scene(root: Path, index: int) -> dict:
    """One scene read back through the strict readers (``datasets.scene_io``, ``datasets.labelme``): a damaged
    file is one DataError naming it. depth: uint16 mm as written (0 = no reading)."""
    from datasets.labelme import load_labelme
    from datasets.scene_io import read_depth_png, read_meta, read_rgb_png

    folder = Path(root) / f"scene_{index:06d}"
    meta = read_meta(folder / "meta.json")
    hw = (meta["height"], meta["width"])
    rgb = read_rgb_png(folder / "rgb.png", hw)
    depth_m = read_depth_png(folder / "depth.png", hw)
    depth = np.where(np.isfinite(depth_m), np.round(depth_m * 1000.0), 0).astype(np.uint16)
    sample = load_labelme(folder / f"{folder.name}.json", strict=False, load_image=False)
    inst = np.zeros(rgb.shape[:2], np.int32)
    for gid, mask in zip(sample.group_ids, sample.masks):
        if gid is not None and mask.shape == inst.shape:
            inst[mask] = int(gid)
    return {"id": folder.name, "rgb": rgb, "depth": depth, "inst": inst, "meta": meta}


def grasp_segments(g: dict) -> np.ndarray:
    """(3, 2, 2) image segments of a grasp: the closing line and the two jaws."""
    c = np.asarray(g["center_px"], float)
    d = np.array([math.cos(g["angle_rad"]), math.sin(g["angle_rad"])])
    n = np.array([-d[1], d[0]])
    half, jaw = g["width_px"] / 2, g["jaw_size_px"] / 2
    a, b = c - d * half, c + d * half
    return np.array([[a, b], [a - n * jaw, a + n * jaw], [b - n * jaw, b + n * jaw]])


def overlay(scene: dict) -> np.ndarray:
    rgb, inst, meta = scene["rgb"], scene["inst"], scene["meta"]
    pal = _palette(len(meta["instances"]))
    out = rgb.copy()
    colour = np.zeros_like(rgb)
    for inst_meta in meta["instances"]:
        colour[inst == inst_meta["group_id"]] = pal[inst_meta["group_id"]]
    m = inst > 0
    out[m] = (0.55 * rgb[m] + 0.45 * colour[m]).astype(np.uint8)
    for im in meta["instances"]:
        x0, y0, x1, y1 = im["bbox_xyxy"]
        if x1 <= x0:
            continue
        tag = f"{im['class']} {im['completeness']:.2f}" + ("*" if im["on_top"] else "")
        cv2.putText(
            out, tag, (x0, max(12, y0 - 3)), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 0), 3, cv2.LINE_AA
        )
        cv2.putText(
            out,
            tag,
            (x0, max(12, y0 - 3)),
            cv2.FONT_HERSHEY_SIMPLEX,
            0.45,
            pal[im["group_id"]],
            1,
            cv2.LINE_AA,
        )
        for g in im["grasps"]:
            col = (0, 255, 0) if g["collision_free"] and g["on_top"] else (255, 60, 60)
            for seg in grasp_segments(g):
                p, q = np.round(seg).astype(int)
                cv2.line(out, tuple(p), tuple(q), col, 2, cv2.LINE_AA)
    cv2.putText(out, scene["id"], (6, 18), cv2.FONT_HERSHEY_SIMPLEX, 0.6, (255, 255, 255), 2, cv2.LINE_AA)
    return out


def contact_sheet(scenes: list[dict], cols: int = 4) -> np.ndarray:
    thumbs = []
    for s in scenes:
        o = overlay(s)
        thumbs.append(
            cv2.resize(o, (THUMB_W, int(THUMB_W * o.shape[0] / o.shape[1])), interpolation=cv2.INTER_AREA)
        )
    rows = math.ceil(len(thumbs) / cols)
    th, tw = thumbs[0].shape[:2]
    sheet = np.full((rows * th, cols * tw, 3), 255, np.uint8)
    for i, t in enumerate(thumbs):
        r, c = divmod(i, cols)
        sheet[r * th : (r + 1) * th, c * tw : (c + 1) * tw] = t
    return sheet


def write_rerun(scenes: list[dict], catalog: list[DrugSpec], path: Path) -> None:
    import rerun as rr

    rec = rr.RecordingStream("pharmagrasp_datagen")
    rec.save(str(path))
    for i, s in enumerate(scenes):
        rec.set_time("scene", sequence=i)
        meta = s["meta"]
        pal = _palette(len(meta["instances"]))
        infos = [rr.AnnotationInfo(id=0, label="background", color=(0, 0, 0))]
        for im in meta["instances"]:
            infos.append(
                rr.AnnotationInfo(
                    id=im["group_id"], label=f"{im['class']}#{im['group_id']}", color=pal[im["group_id"]]
                )
            )
        rec.log("camera", rr.AnnotationContext(infos))
        rec.log("camera/rgb", rr.Image(s["rgb"]))
        rec.log("camera/depth", rr.DepthImage(s["depth"], meter=1000.0))
        rec.log("camera/instances", rr.SegmentationImage(s["inst"].astype(np.uint16)))
        strips, colours, labels = [], [], []
        for im in meta["instances"]:
            for g in im["grasps"]:
                for seg in grasp_segments(g):
                    strips.append(seg)
                    colours.append((0, 255, 0) if g["collision_free"] and g["on_top"] else (255, 60, 60))
                    labels.append(im["class"])
        rec.log(
            "camera/grasps",
            rr.LineStrips2D(strips, colors=colours, labels=labels) if strips else rr.Clear(recursive=False),
        )
    rec.flush()
    rec.disconnect()


def write_previews(root: str | Path, indices: list[int], catalog: list[DrugSpec]) -> list[Path]:
    """contact_sheet.png and preview.rrd at the data-set root, for the scenes ``indices``."""
    root = Path(root)
    scenes = [load_scene(root, i) for i in indices]
    sheet_path, rrd_path = root / "contact_sheet.png", root / "preview.rrd"
    tmp = root / f".contact_sheet.{os.getpid()}.tmp.png"
    cv2.imwrite(str(tmp), cv2.cvtColor(contact_sheet(scenes), cv2.COLOR_RGB2BGR))
    os.replace(tmp, sheet_path)
    tmp_rrd = root / f".preview.{os.getpid()}.tmp.rrd"
    write_rerun(scenes, catalog, tmp_rrd)
    os.replace(tmp_rrd, rrd_path)
    return [sheet_path, rrd_path]
