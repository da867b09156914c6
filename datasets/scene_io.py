"""Strict readers of one generated scene folder (the data contract of ``sim_datagen``, README "Synthetic data"),
and ``check_scene``, the contract check of a whole folder. Pure numpy/OpenCV (no torch): inference may import it.

``scene_XXXXXX/``: ``rgb.png`` (H, W, 3) 8-bit, ``depth.png`` (H, W) uint16 millimetres with 0 = no reading,
``rgb_lr.png`` (a smaller 8-bit copy), ``scene_XXXXXX.json`` (LabelMe, imagePath rgb.png) and ``meta.json``
(scene_id, seed, width, height, camera K 3x3 and T_world_cam 4x4, instances with group_id, class and grasps).
Every reader raises one ``DataError`` naming the file and what is wrong; a depth map with no valid pixel is
returned (all NaN) with a ``UserWarning`` naming the file.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import cv2
import numpy as np

from datasets.errors import DataError
from datasets.json_io import read_json

SCENE_FILES = ("rgb.png", "depth.png", "rgb_lr.png", "meta.json")
GRASP_FIELDS = ("center_px", "angle_rad", "width_px", "jaw_size_px")


def _imread(path: Path, flags: int) -> np.ndarray:
    path = Path(path)
    if not path.is_file():
        raise DataError(f"{path}: image not found" + (" (it is a folder)" if path.is_dir() else ""))
    try:
        img = cv2.imread(str(path), flags)
    except cv2.error as e:  # e.g. a header declaring more than CV_IO_MAX_IMAGE_PIXELS (a decompression bomb)
        raise DataError(f"{path}: OpenCV refuses to read it ({str(e).strip().splitlines()[-1][:160]})") from None
    if img is None or img.size == 0:
        raise DataError(f"{path}: not a readable image (truncated or not a PNG?); re-generate the scene")
    return img


def _check_hw(path: Path, img: np.ndarray, expect_hw) -> None:
    if expect_hw is not None and tuple(img.shape[:2]) != tuple(expect_hw):
        raise DataError(
            f"{path}: image is {img.shape[1]}x{img.shape[0]} (WxH) but the scene is "
            f"{expect_hw[1]}x{expect_hw[0]}; the files belong to different scenes"
        )


def read_rgb_png(path: str | Path, expect_hw: tuple[int, int] | None = None) -> np.ndarray:
    """An 8-bit colour PNG -> (H, W, 3) uint8 RGB. Grey, alpha, 16-bit or wrong-size files are a DataError:
    the generator writes 8-bit BGR PNGs, so anything else is not a scene image."""
    path = Path(path)
    img = _imread(path, cv2.IMREAD_UNCHANGED)
    if img.dtype != np.uint8:
        raise DataError(f"{path}: a {img.dtype} image; scene images are 8-bit RGB PNGs")
    if img.ndim != 3 or img.shape[2] != 3:
        what = "grey" if img.ndim == 2 else f"{img.shape[2]}-channel"
        raise DataError(f"{path}: a {what} image; scene images are 8-bit RGB PNGs (no alpha)")
    _check_hw(path, img, expect_hw)
    return cv2.cvtColor(img, cv2.COLOR_BGR2RGB)


def read_depth_png(path: str | Path, expect_hw: tuple[int, int] | None = None, unit_m: float = 1e-3) -> np.ndarray:
    """``depth.png`` (uint16 millimetres, 0 = no reading) -> (H, W) float32 metres, NaN where invalid.

    An 8-bit or colour PNG is a DataError (millimetres do not fit 8 bits: it is not a depth map); a map with
    no valid pixel (all zeros) is returned all-NaN with a warning naming the file."""
    path = Path(path)
    d = _imread(path, cv2.IMREAD_UNCHANGED)
    if d.ndim != 2:
        raise DataError(f"{path}: a {d.shape[2]}-channel image; depth.png is single-channel uint16 millimetres")
    if d.dtype != np.uint16:
        raise DataError(
            f"{path}: a {d.dtype} image; depth.png must be uint16 millimetres (an 8-bit depth PNG has lost its "
            "range: re-export it as 16-bit)"
        )
    _check_hw(path, d, expect_hw)
    out = d.astype(np.float32) * np.float32(unit_m)
    out[d == 0] = np.nan
    if not np.isfinite(out).any():
        warnings.warn(f"{path}: no valid depth pixel (all zeros): every depth is NaN", UserWarning, stacklevel=2)
    return out


def _finite_matrix(path: Path, value, shape: tuple[int, int], field: str) -> np.ndarray:
    try:
        m = np.asarray(value, dtype=np.float64)
        ok = m.shape == shape and bool(np.isfinite(m).all())
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise DataError(f"{path}: '{field}' must be a {shape[0]}x{shape[1]} matrix of finite numbers")
    return m


def _number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def grasp_labels_version(meta: dict) -> int:
    """meta.json ``grasp_labels``: the version of the rule that labelled the scene's grasps
    (``sim_datagen.grasps.GRASP_LABELS_VERSION``); a scene written before the field has version 1."""
    return int(meta.get("grasp_labels", 1))


def read_meta(path: str | Path) -> dict:
    """``meta.json`` -> its dict, after checking every field the readers use (the message names the field)."""
    path = Path(path)
    meta = read_json(path, "meta.json", "re-generate the scene with python -m sim_datagen")
    if not isinstance(meta, dict):
        raise DataError(f"{path}: meta.json must be a JSON object, got {type(meta).__name__}")
    for key in ("width", "height"):
        v = meta.get(key)
        if not (isinstance(v, int) and not isinstance(v, bool) and 0 < v <= 100_000):
            raise DataError(f"{path}: '{key}' must be a positive int (pixels), got {str(v)[:40]}")
    if not isinstance(meta.get("scene_id"), str):
        raise DataError(f"{path}: 'scene_id' must be the scene's folder name, got {str(meta.get('scene_id'))[:40]}")
    cam = meta.get("camera")
    if not isinstance(cam, dict):
        raise DataError(f"{path}: 'camera' must be an object with K and T_world_cam")
    _finite_matrix(path, cam.get("K"), (3, 3), "camera.K")
    _finite_matrix(path, cam.get("T_world_cam"), (4, 4), "camera.T_world_cam")
    inst = meta.get("instances")
    if not isinstance(inst, list):
        raise DataError(f"{path}: 'instances' must be a list")
    seen = set()
    for i, it in enumerate(inst):
        where = f"{path}: instances[{i}]"
        if not isinstance(it, dict):
            raise DataError(f"{where} must be an object")
        gid = it.get("group_id")
        if not (isinstance(gid, int) and not isinstance(gid, bool) and gid > 0) or gid in seen:
            raise DataError(f"{where}.group_id must be a unique positive int, got {str(gid)[:40]}")
        seen.add(gid)
        if not isinstance(it.get("class"), str):
            raise DataError(f"{where}.class must be a class name, got {str(it.get('class'))[:40]}")
        c = it.get("completeness", 0.0)
        if not (_number(c) and 0.0 <= c <= 1.0):
            raise DataError(f"{where}.completeness must be in [0, 1], got {str(c)[:40]}")
        grasps = it.get("grasps", [])
        if not isinstance(grasps, list):
            raise DataError(f"{where}.grasps must be a list")
        for k, g in enumerate(grasps):
            gw = f"{where}.grasps[{k}]"
            if not isinstance(g, dict):
                raise DataError(f"{gw} must be an object")
            c = g.get("center_px")
            if not (isinstance(c, list) and len(c) == 2 and all(_number(v) for v in c)):
                raise DataError(f"{gw}.center_px must be [u, v] finite numbers, got {str(c)[:60]}")
            for key in GRASP_FIELDS[1:]:
                if not _number(g.get(key)):
                    raise DataError(f"{gw}.{key} must be a finite number, got {str(g.get(key))[:40]}")
            if g["width_px"] < 0 or g["jaw_size_px"] < 0:
                raise DataError(f"{gw}: width_px and jaw_size_px must be >= 0")
    return meta


def check_scene(scene_dir: str | Path, lowres_scale: float | None = 0.5) -> list[str]:
    """The contract check of one scene folder: every file present and readable, sizes consistent, the LabelMe
    file loads (imagePath rgb.png, group_ids = meta's instances), meta.json valid. Returns the problems ([] = ok)."""
    from datasets.labelme import load_labelme

    d = Path(scene_dir)
    problems = []
    missing = [f for f in (*SCENE_FILES, f"{d.name}.json") if not (d / f).is_file()]
    if missing:
        return [f"{d}: missing {missing}"]
    try:
        meta = read_meta(d / "meta.json")
        hw = (meta["height"], meta["width"])
        if meta["scene_id"] != d.name:
            problems.append(f"{d}/meta.json: scene_id {meta['scene_id']!r} is not the folder name")
        read_rgb_png(d / "rgb.png", hw)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            read_depth_png(d / "depth.png", hw)
        if lowres_scale:
            read_rgb_png(d / "rgb_lr.png", (round(hw[0] * lowres_scale), round(hw[1] * lowres_scale)))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            s = load_labelme(d / f"{d.name}.json", strict=False, load_image=False)
        if (s.height, s.width) != hw:
            problems.append(f"{d}: LabelMe size {s.width}x{s.height} is not meta's {hw[1]}x{hw[0]}")
        gids = {g for g in s.group_ids if g is not None}
        known = {it["group_id"] for it in meta["instances"]}
        if not gids <= known:
            problems.append(f"{d}: LabelMe group_ids {sorted(gids - known)} are not instances of meta.json")
    except DataError as e:
        problems.append(str(e))
    return problems
