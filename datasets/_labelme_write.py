"""Writing LabelMe JSON (re-exported by ``datasets.labelme``): instance masks -> shapes -> a file that labelme's
own LabelFile loads and ``load_labelme`` reads back to the same masks."""

from __future__ import annotations

import base64
import json
import os
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from datasets._masks import mask_to_shapes

LABELME_VERSION = "6.3.1"  # the format version written by write_labelme


def masks_to_labelme_shapes(
    masks: np.ndarray,
    labels: Sequence[str],
    group_ids: Sequence[int | None] | None = None,
    exact: bool = True,
) -> list[dict]:
    """Instance masks (N,H,W) -> labelme shapes: one polygon per connected part, all parts of an instance sharing
    its group_id (default: the instance index). ``exact`` writes parts a polygon cannot reproduce as ``mask``
    shapes, so load_labelme gives back the same masks (for non-overlapping masks)."""
    group_ids = list(range(len(masks))) if group_ids is None else list(group_ids)
    shapes = []
    for mask, label, gid in zip(masks, labels, group_ids, strict=True):
        shapes += mask_to_shapes(np.asarray(mask, bool), label, gid, exact=exact)
    return shapes


def write_labelme(
    json_path: str | os.PathLike,
    shapes: Sequence[dict],
    image_path: str | os.PathLike,
    height: int,
    width: int,
    image_data: bytes | None = None,
    flags: Mapping[str, bool] | None = None,
) -> Path:
    """Write a LabelMe JSON that labelme's LabelFile loads; atomic (temp file + os.replace).

    ``image_path`` is stored relative to the JSON's folder; ``image_data`` (the image file's bytes) is embedded
    as base64 when given, else imageData is null."""
    json_path = Path(json_path)
    rel = os.path.relpath(Path(image_path).absolute(), json_path.parent.absolute())
    payload = {
        "version": LABELME_VERSION,
        "flags": dict(flags or {}),
        "shapes": [dict(s) for s in shapes],
        "imagePath": Path(rel).as_posix(),
        "imageData": None if image_data is None else base64.b64encode(image_data).decode("ascii"),
        "imageHeight": int(height),
        "imageWidth": int(width),
    }
    atomic_write_text(json_path, json.dumps(payload, indent=2, ensure_ascii=False))
    return json_path


def atomic_write_text(path: Path, text: str) -> None:
    """Write text to a temp file beside ``path``, then os.replace it into place."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
