"""albumentations pipelines for instance segmentation (YOLOv5 scratch augmentation defaults).

Instances travel through albumentations as ONE instance-id map (``mask``, uint16, 0 = background), so every
geometric transform moves all instance masks identically and cheaply; boxes are re-derived afterwards as the
tight boxes of the transformed masks (exact under rotation and cropping, where transformed box corners are
not). Grasp keypoints (x, y, angle) ride along as albumentations keypoints tagged with their instance id and
are kept only while their instance is still visible. Mosaic is ``A.Mosaic`` (2x2) over the same targets, with
the instance ids of the other images offset so they never collide.
"""

from __future__ import annotations

from dataclasses import dataclass

import albumentations as A
import cv2
import numpy as np

PAD_VALUE = 114  # YOLOv5's grey letterbox fill


@dataclass
class Sample:
    """One scene at cache resolution: RGB image, instance-id map, class of each instance id."""

    image: np.ndarray  # (H, W, 3) uint8 RGB
    instances: np.ndarray  # (H, W) uint16, k+1 = instance k, 0 = background
    class_ids: np.ndarray  # (N,) int64, class of instance k
    keypoints: np.ndarray | None = None  # (K, 3) x, y, angle_deg
    keypoint_instance: np.ndarray | None = None  # (K,) instance index k of each keypoint


def build_transform(
    imgsz: int,
    augment: bool,
    hsv_h: float = 0.015,
    hsv_s: float = 0.7,
    hsv_v: float = 0.4,
    degrees: float = 0.0,
    translate: float = 0.1,
    scale: float = 0.5,
    fliplr: float = 0.5,
    flipud: float = 0.0,
    mosaic: float = 1.0,
) -> A.Compose:
    """Letterbox to imgsz x imgsz (centre pad, grey), and for training: mosaic, affine, flips, colour."""
    ops: list = []
    if augment and mosaic > 0:
        ops.append(
            A.Mosaic(
                grid_yx=(2, 2),
                target_size=(imgsz, imgsz),
                cell_shape=(imgsz, imgsz),
                center_range=(0.3, 0.7),
                fit_mode="contain",
                fill=PAD_VALUE,
                fill_mask=0,
                p=mosaic,
            )
        )
    ops.append(
        A.PadIfNeeded(
            imgsz, imgsz, position="center", border_mode=cv2.BORDER_CONSTANT, fill=PAD_VALUE, fill_mask=0
        )
    )
    if augment:
        ops += [
            A.Affine(
                scale=(1 - scale, 1 + scale),
                translate_percent=(-translate, translate),
                rotate=(-degrees, degrees),
                border_mode=cv2.BORDER_CONSTANT,
                fill=PAD_VALUE,
                fill_mask=0,
                p=1.0,
            ),
            A.HorizontalFlip(p=fliplr),
            A.VerticalFlip(p=flipud),
            A.ColorJitter(brightness=hsv_v, contrast=0.0, saturation=hsv_s, hue=hsv_h, p=1.0),
        ]
    return A.Compose(
        ops,
        keypoint_params=A.KeypointParams(
            format="xya", angle_in_degrees=True, remove_invisible=True, label_fields=["kp_ids"]
        ),
        strict=True,
    )


def resize_longest(sample: Sample, size: int) -> tuple[Sample, float]:
    """Resize so the longest side is ``size`` (bilinear image, nearest instances), as the letterbox does."""
    h, w = sample.image.shape[:2]
    r = size / max(h, w)
    if r == 1:
        return sample, 1.0
    nw, nh = round(w * r), round(h * r)
    kps = None if sample.keypoints is None else sample.keypoints * np.array([r, r, 1.0], dtype=np.float32)
    return (
        Sample(
            cv2.resize(sample.image, (nw, nh), interpolation=cv2.INTER_LINEAR),
            cv2.resize(sample.instances, (nw, nh), interpolation=cv2.INTER_NEAREST),
            sample.class_ids,
            kps,
            sample.keypoint_instance,
        ),
        r,
    )


def _as_item(sample: Sample, id_offset: int) -> dict:
    ins = sample.instances.astype(np.uint16)
    if id_offset:
        ins = np.where(ins > 0, ins + id_offset, 0).astype(np.uint16)
    kps = np.zeros((0, 3), np.float32) if sample.keypoints is None else sample.keypoints.astype(np.float32)
    kp_ids = (
        np.zeros(0, np.int64)
        if sample.keypoint_instance is None
        else sample.keypoint_instance + 1 + id_offset
    )
    return {"image": sample.image, "mask": ins, "keypoints": kps, "kp_ids": kp_ids}


def apply_transform(
    transform: A.Compose, sample: Sample, others: list[Sample] | None = None, min_area: int = 8
) -> dict:
    """Run ``transform`` and turn the instance map back into per-instance masks, classes and tight boxes.

    Returns dict: image (S, S, 3) uint8, masks (N, S, S) bool, class_ids (N,), boxes (N, 4) xyxy float32
    (x2/y2 exclusive), keypoints (K, 3), keypoint_instance (K,) indices into the returned instances.
    Instances left with fewer than ``min_area`` pixels, or under 2 px wide/high, are dropped.
    """
    others = others or []
    offsets, classes = [0], [np.asarray(sample.class_ids, np.int64)]
    for o in others:
        offsets.append(offsets[-1] + len(classes[-1]))
        classes.append(np.asarray(o.class_ids, np.int64))
    class_of_id = np.concatenate([[-1], *classes])  # instance id (1-based, offset) -> class
    data = _as_item(sample, 0)
    if others:
        data["mosaic_metadata"] = [_as_item(o, off) for o, off in zip(others, offsets[1:])]
    out = transform(**data)
    ins = out["mask"]
    ids, counts = np.unique(ins, return_counts=True)
    keep_ids = []
    masks, boxes = [], []
    for i, c in zip(ids, counts):
        if i == 0 or c < min_area:
            continue
        m = ins == i
        ys, xs = np.nonzero(m.any(1))[0], np.nonzero(m.any(0))[0]
        box = np.array([xs[0], ys[0], xs[-1] + 1, ys[-1] + 1], np.float32)
        if box[2] - box[0] < 2 or box[3] - box[1] < 2:
            continue
        keep_ids.append(int(i))
        masks.append(m)
        boxes.append(box)
    s_h, s_w = ins.shape
    kps = np.asarray(out["keypoints"], np.float32).reshape(-1, 3)
    kp_ids = np.asarray(out["kp_ids"]).astype(np.int64).reshape(-1)
    index_of = {iid: k for k, iid in enumerate(keep_ids)}
    kp_keep = np.array([int(i) in index_of for i in kp_ids], bool)
    return {
        "image": out["image"],
        "masks": np.stack(masks) if masks else np.zeros((0, s_h, s_w), bool),
        "class_ids": class_of_id[keep_ids].astype(np.int64) if keep_ids else np.zeros(0, np.int64),
        "boxes": np.stack(boxes) if boxes else np.zeros((0, 4), np.float32),
        "keypoints": kps[kp_keep],
        "keypoint_instance": np.array([index_of[int(i)] for i in kp_ids[kp_keep]], np.int64),
    }
