"""COCO instance-segmentation export of LabelMe samples, and predictions in COCO results format, for
pycocotools' ``COCOeval(iouType="segm")``.

Category ids are ``class_id + 1`` (COCO reserves no id, but 0 reads as background in most tools); the names are
``class_names[class_id]``. Segmentations are uncompressed-to-string RLE from ``pycocotools.mask.encode``; bbox is
COCO's ``[x, y, w, h]`` of the mask (w = pixel width, consistent with LabelmeSample.boxes' exclusive x2).
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import tempfile
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from pycocotools import mask as mask_utils
from pycocotools.coco import COCO

from datasets.errors import DataError
from datasets.labelme import LabelmeSample

CATEGORY_OFFSET = 1  # COCO category id = class id + CATEGORY_OFFSET


def encode_masks(masks: np.ndarray) -> list[dict]:
    """(N,H,W) bool/0-1 (float: > 0.5) -> N COCO RLEs with ``counts`` as str (JSON-ready)."""
    masks = np.asarray(masks)
    if masks.ndim != 3:
        raise ValueError(f"masks must be (N,H,W), got shape {masks.shape}")
    binary = masks > 0.5 if np.issubdtype(masks.dtype, np.floating) else masks != 0
    rles = mask_utils.encode(np.asfortranarray(binary.transpose(1, 2, 0).astype(np.uint8)))
    for rle in rles:
        rle["counts"] = rle["counts"].decode("ascii")
    return rles


def to_coco(
    samples: Sequence[LabelmeSample], class_names: Sequence[str], image_ids: Sequence[int] | None = None
) -> dict:
    """Ground truth in COCO format: images, annotations (RLE, area, bbox xywh, iscrowd 0), categories.

    ``image_ids`` default to 1..len(samples). Each sample's class ids must index ``class_names`` and agree
    with its labels (else DataError: the class map and the names differ)."""
    ids = list(range(1, len(samples) + 1)) if image_ids is None else [int(i) for i in image_ids]
    if len(ids) != len(samples) or len(set(ids)) != len(ids):
        raise ValueError(f"image_ids must be {len(samples)} unique ints, got {list(image_ids)!r:.120}")
    names = list(class_names)
    images, annotations = [], []
    for sample, image_id in zip(samples, ids):
        images.append(
            {
                "id": image_id,
                "file_name": str(sample.image_path or sample.json_path),
                "height": int(sample.height),
                "width": int(sample.width),
            }
        )
        for cid, label in zip(sample.class_ids.tolist(), sample.labels):
            if not 0 <= cid < len(names) or names[cid] != label:
                have = repr(names[cid]) if 0 <= cid < len(names) else f"out of range ({len(names)} names)"
                raise DataError(
                    f"{sample.json_path}: label {label!r} has class id {cid}, but class_names[{cid}] is {have}; "
                    "load the samples with class_map=class_names"
                )
        if not len(sample):
            continue
        rles = encode_masks(sample.masks)
        areas, boxes = mask_utils.area(rles), mask_utils.toBbox(rles)
        for k, rle in enumerate(rles):
            annotations.append(
                {
                    "id": len(annotations) + 1,
                    "image_id": image_id,
                    "category_id": int(sample.class_ids[k]) + CATEGORY_OFFSET,
                    "segmentation": rle,
                    "area": float(areas[k]),
                    "bbox": [float(v) for v in boxes[k]],
                    "iscrowd": 0,
                }
            )
    categories = [
        {"id": i + CATEGORY_OFFSET, "name": n, "supercategory": "drug"} for i, n in enumerate(names)
    ]
    return {
        "info": {"description": "PharmaGrasp LabelMe export", "version": "1.0"},
        "images": images,
        "annotations": annotations,
        "categories": categories,
    }


def load_coco(source: str | os.PathLike | dict) -> COCO:
    """A pycocotools COCO from a file or a dict, without its console chatter."""
    with contextlib.redirect_stdout(io.StringIO()):
        if isinstance(source, dict):
            coco = COCO()
            coco.dataset = source
            coco.createIndex()
            return coco
        return COCO(str(source))


def write_coco(
    samples: Sequence[LabelmeSample],
    path: str | os.PathLike,
    class_names: Sequence[str],
    image_ids: Sequence[int] | None = None,
) -> Path:
    """to_coco -> JSON at ``path``: written to a temp file, loaded back by pycocotools, then os.replace'd."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            json.dump(to_coco(samples, class_names, image_ids), f)
        load_coco(tmp)  # pycocotools must read it before it takes the real name
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def predictions_to_coco(
    image_id: int, masks: np.ndarray, scores: np.ndarray, class_ids: np.ndarray
) -> list[dict]:
    """One image's predicted instances -> COCO results (``image_id, category_id, segmentation, score, bbox``).

    masks (N,H,W) bool or probabilities (thresholded at 0.5); scores (N,); class_ids (N,) 0-based like
    LabelmeSample.class_ids. Concatenate the lists of all images and pass them to ``COCO.loadRes`` (which
    refuses an empty list: skip evaluation when there are no predictions at all)."""
    masks, scores, class_ids = np.asarray(masks), np.asarray(scores, float), np.asarray(class_ids)
    if not (len(masks) == len(scores) == len(class_ids)):
        raise ValueError(
            f"masks, scores, class_ids lengths differ: {len(masks)}, {len(scores)}, {len(class_ids)}"
        )
    if not len(masks):
        return []
    rles = encode_masks(masks)
    boxes = mask_utils.toBbox(rles)
    return [
        {
            "image_id": int(image_id),
            "category_id": int(class_ids[k]) + CATEGORY_OFFSET,
            "segmentation": rle,
            "score": float(scores[k]),
            "bbox": [float(v) for v in boxes[k]],
        }
        for k, rle in enumerate(rles)
    ]
