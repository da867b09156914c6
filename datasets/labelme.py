"""LabelMe JSON -> instance masks, classes and boxes (users' own photos and the synthetic scenes alike).

Semantics (labelme 6.3.1, ``labelme.utils.shapes_to_label``):
- Area shapes ``polygon``, ``rectangle`` (2 corners), ``circle`` (centre + a point on the rim),
  ``oriented_rectangle`` (4 corners) and ``mask`` (a base64 PNG of its 2-point *inclusive* box) are read.
  ``point``, ``points``, ``line`` and ``linestrip`` carry no area: they are skipped with a ``LabelmeWarning``
  (also under ``strict=True``). Any other ``shape_type`` is a ``DataError``.
- Shapes sharing ``(label, group_id)`` are OR-ed into one instance; a shape with a null ``group_id`` is its own
  instance. Instances are ordered by first appearance in the file.
- Where shapes of different instances overlap, the later shape in the file owns the pixel, exactly as
  ``shapes_to_label`` paints its instance map; so ``masks[k] == (ins == k + 1)`` for labelme's ``ins``.
- The image is ``imageData`` (base64) when present, else ``imagePath`` relative to the JSON (EXIF orientation
  applied, as labelme does). ``imageHeight``/``imageWidth`` must agree with it.
- Boxes are the tight boxes of the masks, xyxy float32, x1/y1 inclusive and x2/y2 *exclusive* (max + 1).

Problems that are the labeller's to fix, not fatal (clipped or dropped, with a ``LabelmeWarning`` naming file and
shape; ``strict=True`` raises ``DataError`` instead): a degenerate shape (polygon with < 3 points, zero area,
zero-size rectangle or circle, empty mask), a shape reaching outside the image (its mask is clipped to the
frame, which is also what labelme draws), and an instance left with no pixels. Everything else (bad JSON,
missing/unreadable image, size mismatch, unknown label, malformed shape) raises ``DataError``.
"""

from __future__ import annotations

import base64
import io
import os
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path, PureWindowsPath

import numpy as np
import PIL.Image
import PIL.ImageOps
from tqdm import tqdm

from datasets._labelme_write import (  # noqa: F401  (public here: the LabelMe writer)
    LABELME_VERSION,
    atomic_write_text,
    masks_to_labelme_shapes,
    write_labelme,
)
from datasets._masks import (
    AREA_SHAPES,
    decode_mask_png,
    masks_to_boxes,
    rasterise,
    shape_area,
    shape_extent,
)
from datasets.errors import ConfigError, DataError
from datasets.json_io import read_json

# The drug catalog's short names (DESIGN.md), in catalog order: class id = index.
DEFAULT_CLASS_NAMES = ("Yun", "Amo", "Yin", "Lia", "Ban", "Hyd", "Niu", "Ory", "VE", "Cel")
IGNORED_SHAPES = ("point", "points", "line", "linestrip")
_POINT_COUNT = {"rectangle": 2, "circle": 2, "mask": 2, "oriented_rectangle": 4}


class LabelmeWarning(UserWarning):
    """A shape was clipped or dropped; the message names the file and the shape."""


@dataclass
class LabelmeSample:
    json_path: Path
    image: np.ndarray | None  # (H,W,3) uint8 RGB, None when load_image=False
    masks: np.ndarray  # (N,H,W) bool, one per instance
    class_ids: np.ndarray  # (N,) int64 through the class map
    labels: list[str]  # (N,) class names
    group_ids: list[int | None]  # (N,) the instance's group_id (None: a lone shape)
    boxes: np.ndarray  # (N,4) float32 xyxy, x2/y2 exclusive
    height: int
    width: int
    image_path: Path | None = None  # the image file; None when the image is embedded as imageData

    def __len__(self) -> int:
        return len(self.labels)


@dataclass
class LoadReport:
    root: Path
    samples: list[LabelmeSample] = field(default_factory=list)
    bad: list[tuple[Path, str]] = field(default_factory=list)  # (json path, why it was not loaded)
    warnings: list[tuple[Path, str]] = field(default_factory=list)  # (json path, clipped/dropped shape)

    @property
    def ok(self) -> bool:
        return not self.bad

    def summary(self) -> str:
        n = len(self.samples) + len(self.bad)
        if not self.bad:
            return f"{self.root}: all {n} LabelMe files loaded ({len(self.warnings)} shape warnings)"
        lines = [
            f"{self.root}: {len(self.bad)} of {n} LabelMe files could not be loaded "
            f"(the other {len(self.samples)} loaded; nothing was modified). Fix these and reload:"
        ]
        lines += [f"  - {msg}" for _, msg in self.bad]
        return "\n".join(lines)


def make_class_map(names: Sequence[str]) -> dict[str, int]:
    """Class names -> contiguous ids 0..K-1 in the given order."""
    if isinstance(names, str) or not isinstance(names, Sequence):
        raise ConfigError(f"class names must be a list of strings, got {names!r}")
    bad = [n for n in names if not isinstance(n, str) or not n]
    if bad:
        raise ConfigError(f"class names must be non-empty strings, got {bad!r} in {list(names)!r}")
    dupes = sorted({n for n in names if list(names).count(n) > 1})
    if dupes:
        raise ConfigError(f"class names must be unique; repeated: {dupes}")
    return {name: i for i, name in enumerate(names)}


def resolve_class_map(class_map: Mapping[str, int] | Sequence[str] | None) -> dict[str, int]:
    """None -> the catalog's 10 short names; a list of names -> make_class_map; a mapping -> checked copy."""
    if class_map is None:
        return make_class_map(DEFAULT_CLASS_NAMES)
    if isinstance(class_map, Mapping):
        out = {}
        for name, cid in class_map.items():
            if (
                not isinstance(name, str)
                or not name
                or isinstance(cid, bool)
                or not isinstance(cid, int)
                or cid < 0
            ):
                raise ConfigError(f"class map entries must be name: non-negative int, got {name!r}: {cid!r}")
            out[name] = int(cid)
        return out
    return make_class_map(class_map)


def load_labelme(
    json_path: str | os.PathLike,
    class_map: Mapping[str, int] | Sequence[str] | None = None,
    strict: bool = False,
    load_image: bool = True,
) -> LabelmeSample:
    """Read one LabelMe JSON into instance masks, class ids and boxes (see the module docstring)."""
    path = Path(json_path)
    cmap = resolve_class_map(class_map)
    raw = _read_json(path)
    image, image_path, height, width = _read_image(path, raw, load_image)

    def complain(msg: str) -> None:
        if strict:
            raise DataError(f"{msg} (strict mode)")
        warnings.warn(msg, LabelmeWarning, stacklevel=3)

    keys: list[tuple] = []  # instance keys in first-appearance order
    shape_lists: list[list[int]] = []
    ins = np.zeros((height, width), dtype=np.int32)  # instance map, 0 = none, painted in file order
    for i, shape in enumerate(raw["shapes"]):
        label, shape_type, points, group_id = _parse_shape(path, i, shape)
        where = f"{path}: shape {i} (label {label!r}, {shape_type})"
        if shape_type in IGNORED_SHAPES:
            warnings.warn(f"{where}: skipped, a {shape_type} has no area", LabelmeWarning, stacklevel=2)
            continue
        if label not in cmap:
            raise DataError(_unknown_label_message(where, label, raw["shapes"], cmap))
        key = (label, group_id) if group_id is not None else (label, None, i)
        if key not in keys:  # numbered at first appearance, like labelme, even if this shape is skipped
            keys.append(key)
            shape_lists.append([])
        k = keys.index(key)
        mask = _shape_mask(where, shape_type, points, shape, height, width, complain)
        if mask is None:
            continue
        shape_lists[k].append(i)
        ins[mask] = k + 1

    masks = np.stack([ins == k + 1 for k in range(len(keys))]) if keys else np.zeros((0, height, width), bool)
    keep = []
    for k, key in enumerate(keys):
        if masks[k].any():
            keep.append(k)
        elif shape_lists[k]:  # (an instance whose shapes were all skipped has been reported already)
            complain(
                f"{path}: instance (label {key[0]!r}, group_id {key[1]}) of shapes {shape_lists[k]} is entirely "
                "covered by later shapes and was dropped; reorder or fix the shapes in labelme"
            )
    masks = masks[keep]
    labels = [keys[k][0] for k in keep]
    return LabelmeSample(
        json_path=path,
        image=image,
        masks=masks,
        class_ids=np.array([cmap[lb] for lb in labels], dtype=np.int64),
        labels=labels,
        group_ids=[keys[k][1] for k in keep],
        boxes=masks_to_boxes(masks),
        height=height,
        width=width,
        image_path=image_path,
    )


def find_labelme_files(root: str | os.PathLike) -> list[Path]:
    """LabelMe JSONs of a folder: ``root/*.json`` (a user's flat folder) and ``root/<id>/<id>.json`` (one scene
    per folder, the synthetic layout, whose other JSONs such as meta.json are not LabelMe). Sorted. Hidden
    entries (a leading dot: temp files, macOS ``._*`` forks) are left out."""
    root = Path(root)
    flat = [p for p in root.glob("*.json") if p.is_file() and not p.name.startswith(".")]
    nested = [
        d / f"{d.name}.json"
        for d in root.iterdir()
        if d.is_dir() and not d.name.startswith(".") and (d / f"{d.name}.json").is_file()
    ]
    return sorted(flat + nested)


def load_labelme_folder(
    root: str | os.PathLike,
    class_map: Mapping[str, int] | Sequence[str] | None = None,
    strict: bool = False,
    load_image: bool = False,
) -> LoadReport:
    """Load every LabelMe file of a folder (see find_labelme_files). Bad files go to ``report.bad`` and never
    stop the others; shape warnings are collected in ``report.warnings`` (one summary warning is issued).
    ``strict=True`` turns shape warnings into bad files and raises one DataError listing all bad files.
    Read-only: nothing in the folder is written or modified. Every sample's masks stay in memory (about 0.3 MB
    per instance at 640x480): to stream a large data set, call load_labelme per item instead."""
    root = Path(root)
    if not root.is_dir():
        raise DataError(
            f"LabelMe folder {root} does not exist or is not a folder; pass the folder of images + JSON"
        )
    files = find_labelme_files(root)
    if not files:
        raise DataError(
            f"LabelMe folder {root} has no .json label files; label the images with labelme first"
        )
    cmap = resolve_class_map(class_map)
    report = LoadReport(root=root)
    for f in tqdm(files, desc=f"LabelMe {root.name}", unit="file", disable=None, leave=False):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", LabelmeWarning)
            try:
                report.samples.append(load_labelme(f, cmap, strict=strict, load_image=load_image))
            except DataError as e:
                report.bad.append((f, str(e)))
            except Exception as e:  # a reader bug must not stop the other files either
                report.bad.append((f, f"{f}: unexpected {type(e).__name__} while reading it ({e}); please report"))
        for w in caught:
            if issubclass(w.category, LabelmeWarning):
                report.warnings.append((f, str(w.message)))
            else:
                warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    if report.warnings:
        n_files = len({p for p, _ in report.warnings})
        warnings.warn(
            f"{root}: {len(report.warnings)} shapes in {n_files} files were clipped or skipped; "
            "see LoadReport.warnings",
            LabelmeWarning,
            stacklevel=2,
        )
    if strict and report.bad:
        raise DataError(report.summary())
    return report


# --- reading helpers ----------------------------------------------------------------------------------------


def _read_json(path: Path) -> dict:
    raw = read_json(path, "LabelMe file", "fix it or re-save it in labelme")
    if not isinstance(raw, dict) or not isinstance(raw.get("shapes"), list):
        raise DataError(
            f"{path}: not a LabelMe file (no 'shapes' list at the top level); is it a labelme JSON?"
        )
    return raw


def _read_image(path: Path, raw: dict, load_image: bool) -> tuple[np.ndarray | None, Path | None, int, int]:
    """The sample's image (or only its checked size), its file, and (height, width)."""
    data, ref = raw.get("imageData"), raw.get("imagePath")
    image_path = None
    try:
        if data:
            source = f"{path}: the embedded imageData"
            blob = base64.b64decode(data, validate=True)
            opener = lambda: PIL.Image.open(io.BytesIO(blob))  # noqa: E731
        else:
            if not isinstance(ref, str) or not ref:
                raise DataError(f"{path}: no imageData and no imagePath; set imagePath to the image file")
            image_path = path.parent / PureWindowsPath(ref).as_posix()
            source = f"{path}: image {image_path} (its imagePath {ref!r})"
            if not image_path.is_file():
                raise DataError(f"{source} is missing; put the image beside the JSON or fix imagePath")
            opener = lambda: PIL.Image.open(image_path)  # noqa: E731
        with opener() as im:
            if load_image:
                if image_path is not None:
                    im = PIL.ImageOps.exif_transpose(im)  # as labelme does for image files
                image = _to_rgb8(im, source)
                height, width = image.shape[:2]
            else:  # header + EXIF only, then a checksum pass (PIL's verify) without decoding pixels
                image = None
                width, height = im.size
                if image_path is not None and _rotated_by_exif(im, image_path):
                    width, height = height, width  # EXIF says rotated by 90 degrees
        with opener() as im:  # chunk checksums: PIL decodes a PNG with a damaged tail without complaint
            im.verify()
    except DataError:
        raise
    except Exception as e:  # PIL raises OSError, ValueError, SyntaxError, DecompressionBombError...
        raise DataError(f"{source} is unreadable ({type(e).__name__}: {e}); re-export the image") from None
    for key, actual in (("imageHeight", height), ("imageWidth", width)):
        declared = raw.get(key)
        if declared is not None and declared != actual:
            raise DataError(
                f"{path}: {key} is {declared!r} but the image is {width}x{height} (WxH); "
                "the JSON belongs to another image or the image was resized: fix imageHeight/imageWidth or relabel"
            )
    return image, image_path, height, width


def _to_rgb8(im: PIL.Image.Image, source: str) -> np.ndarray:
    """(H,W,3) uint8 RGB. PIL's convert("RGB") clips a 16-bit grey image at 255 (a white picture), so 16-bit
    values are scaled to 8 bits (/ 257) with a warning; 32-bit integer or float images are a DataError."""
    if im.mode.startswith("I;16"):
        warnings.warn(f"{source}: a 16-bit image, scaled to 8 bits for training", LabelmeWarning, stacklevel=4)
        grey = np.round(np.asarray(im, dtype=np.float64) / 257.0).astype(np.uint8)
        return np.repeat(grey[..., None], 3, axis=2)
    if im.mode in ("I", "F"):
        raise DataError(f"{source} is a {im.mode}-mode (32-bit) image; save it as an 8-bit RGB image")
    return np.asarray(im.convert("RGB"), dtype=np.uint8)


def _rotated_by_exif(im: PIL.Image.Image, image_path: Path) -> bool:
    """Does the file's EXIF orientation turn it by 90 degrees? (A PNG's EXIF may sit after its pixels, where
    PIL decodes the whole image to reach it, so PNGs without an eXIf chunk are not asked.)"""
    if im.format == "PNG" and b"eXIf" not in image_path.read_bytes():
        return False
    return im.getexif().get(0x0112, 1) in (5, 6, 7, 8)


def _parse_shape(path: Path, i: int, shape) -> tuple[str, str, np.ndarray, int | None]:
    if not isinstance(shape, dict):
        raise DataError(f"{path}: shape {i} is not an object; fix the 'shapes' list")
    label = shape.get("label")
    if not isinstance(label, str) or not label:
        raise DataError(f"{path}: shape {i} has no label (got {label!r}); label it in labelme")
    shape_type = shape.get("shape_type") or "polygon"
    where = f"{path}: shape {i} (label {label!r}, {shape_type})"
    if not isinstance(shape_type, str) or shape_type not in (*AREA_SHAPES, "mask", *IGNORED_SHAPES):
        raise DataError(
            f"{where}: unknown shape_type; supported: {', '.join((*AREA_SHAPES, 'mask'))} "
            f"(ignored: {', '.join(IGNORED_SHAPES)})"
        )
    raw_points = shape.get("points")
    try:
        points = np.asarray(raw_points)  # numbers only: no strings or booleans converted behind the user's back
        ok = points.dtype.kind in "iuf" and points.ndim == 2 and points.shape[1] == 2 and len(points) > 0
        points = points.astype(np.float64)
        ok = ok and bool(np.isfinite(points).all())
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise DataError(
            f"{where}: 'points' must be a non-empty list of [x, y] numbers, got {raw_points!r:.80}"
        )
    group_id = shape.get("group_id")
    if group_id is not None and (isinstance(group_id, bool) or not isinstance(group_id, int)):
        raise DataError(f"{where}: group_id must be an integer or null, got {group_id!r}")
    return label, shape_type, points, group_id


def _unknown_label_message(where: str, label: str, shapes: list, cmap: dict[str, int]) -> str:
    others = sorted(
        {s.get("label") for s in shapes if isinstance(s, dict) and isinstance(s.get("label"), str)}
        - set(cmap)
        - {label}
    )
    also = f" (this file also has unknown labels {others})" if others else ""
    return (
        f"{where}: label {label!r} is not in the class map{also}. Known labels: {', '.join(cmap)}. "
        "Fix the label in labelme, or add it to the class names of your data config (the class map)"
    )


def _shape_mask(where, shape_type, points, shape, height, width, complain) -> np.ndarray | None:
    """The (H,W) bool mask of one area shape, or None (degenerate/outside, after complain())."""
    need = _POINT_COUNT.get(shape_type)
    if need is not None and len(points) != need:
        raise DataError(f"{where}: a {shape_type} needs exactly {need} points, got {len(points)}; redraw it")
    if shape_type == "mask":
        return _mask_shape(where, points, shape, height, width, complain)
    if len(points) < 3 and shape_type == "polygon":
        complain(
            f"{where}: degenerate polygon with {len(points)} points (< 3), skipped; redraw it in labelme"
        )
        return None
    if shape_area(shape_type, points) <= 0:
        complain(f"{where}: degenerate {shape_type} of zero area, skipped; redraw it in labelme")
        return None
    mask = rasterise(shape_type, points, height, width)
    lo, hi = shape_extent(shape_type, points)
    if not mask.any():
        complain(
            f"{where}: lies entirely outside the {width}x{height} image (x {lo[0]:.1f}..{hi[0]:.1f}, "
            f"y {lo[1]:.1f}..{hi[1]:.1f}), skipped; move it inside in labelme"
        )
        return None
    # pixel centres sit on integer coordinates, so the image spans -0.5 .. size - 0.5
    if lo[0] < -0.5 or lo[1] < -0.5 or hi[0] > width - 0.5 or hi[1] > height - 0.5:
        complain(
            f"{where}: reaches outside the {width}x{height} image (x {lo[0]:.1f}..{hi[0]:.1f}, "
            f"y {lo[1]:.1f}..{hi[1]:.1f}); its mask was clipped to the image. Move its points inside in labelme"
        )
    return mask


def _mask_shape(where, points, shape, height, width, complain) -> np.ndarray | None:
    """A labelme ``mask`` shape: its PNG placed at the inclusive box ``points`` (truncated to int, as labelme)."""
    try:
        crop = decode_mask_png(shape.get("mask") or "")
    except Exception as e:
        raise DataError(f"{where}: its 'mask' is not a readable base64 PNG ({e}); redraw the mask") from None
    (x1, y1), (x2, y2) = points.astype(int)
    if crop.shape != (y2 - y1 + 1, x2 - x1 + 1):
        raise DataError(
            f"{where}: the mask PNG is {crop.shape[1]}x{crop.shape[0]} (WxH) but its box [{x1},{y1}]-[{x2},{y2}] "
            f"is {x2 - x1 + 1}x{y2 - y1 + 1}; redraw the mask"
        )
    if not crop.any():
        complain(f"{where}: degenerate mask with no pixels set, skipped")
        return None
    if x1 < 0 or y1 < 0 or x2 >= width or y2 >= height:
        complain(
            f"{where}: mask box [{x1},{y1}]-[{x2},{y2}] reaches outside the {width}x{height} image; clipped"
        )
    mask = np.zeros((height, width), dtype=bool)
    cx1, cy1, cx2, cy2 = max(x1, 0), max(y1, 0), min(x2, width - 1), min(y2, height - 1)
    if cx1 > cx2 or cy1 > cy2 or not crop[cy1 - y1 : cy2 - y1 + 1, cx1 - x1 : cx2 - x1 + 1].any():
        complain(f"{where}: mask lies entirely outside the image, skipped")
        return None
    mask[cy1 : cy2 + 1, cx1 : cx2 + 1] = crop[cy1 - y1 : cy2 - y1 + 1, cx1 - x1 : cx2 - x1 + 1]
    return mask
