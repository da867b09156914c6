"""Instance-mask metrics with pycocotools: COCO ground truth from masks, COCOeval(iouType="segm") per class,
and precision/recall at a confidence with greedy matching at mask IoU 0.5.

Category ids in the COCO objects are ``class_id + 1`` (COCO's 1-based convention); everything returned is
indexed by the 0-based class id.
"""

from __future__ import annotations

import contextlib
import io
from dataclasses import dataclass, field

import numpy as np
from pycocotools import mask as mask_utils
from pycocotools.coco import COCO
from pycocotools.cocoeval import COCOeval


def masks_to_rles(masks: np.ndarray) -> list[dict]:
    """(n, H, W) bool -> COCO RLEs with str counts (JSON-safe)."""
    if len(masks) == 0:
        return []
    rles = mask_utils.encode(np.asfortranarray(masks.transpose(1, 2, 0).astype(np.uint8)))
    for r in rles:
        r["counts"] = r["counts"].decode("ascii")
    return rles


@dataclass
class ImageEval:
    """What one image contributes: ground truth and predictions as RLEs (original pixels)."""

    image_id: int
    height: int
    width: int
    gt_rles: list[dict]
    gt_classes: np.ndarray  # (g,) int
    pred_rles: list[dict] = field(default_factory=list)
    pred_classes: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    pred_scores: np.ndarray = field(default_factory=lambda: np.zeros(0, np.float32))
    file_name: str = ""


def build_coco_gt(images: list[ImageEval], class_names: list[str]) -> COCO:
    """A pycocotools COCO object of the ground truth of ``images``."""
    anns, ann_id = [], 1
    for im in images:
        boxes = mask_utils.toBbox(im.gt_rles) if im.gt_rles else np.zeros((0, 4))
        areas = mask_utils.area(im.gt_rles) if im.gt_rles else np.zeros(0)
        for rle, c, box, area in zip(im.gt_rles, im.gt_classes, boxes, areas):
            anns.append(
                {
                    "id": ann_id,
                    "image_id": im.image_id,
                    "category_id": int(c) + 1,
                    "segmentation": rle,
                    "area": float(area),
                    "bbox": [float(v) for v in box],
                    "iscrowd": 0,
                }
            )
            ann_id += 1
    dataset = {
        "images": [
            {"id": im.image_id, "height": im.height, "width": im.width, "file_name": im.file_name}
            for im in images
        ],
        "annotations": anns,
        "categories": [{"id": i + 1, "name": n} for i, n in enumerate(class_names)],
    }
    coco = COCO()
    coco.dataset = dataset
    with contextlib.redirect_stdout(io.StringIO()):
        coco.createIndex()
    return coco


def predictions_to_results(images: list[ImageEval]) -> list[dict]:
    """COCO result dicts (segm) of every prediction of ``images``."""
    return [
        {"image_id": im.image_id, "category_id": int(c) + 1, "segmentation": rle, "score": float(s)}
        for im in images
        for rle, c, s in zip(im.pred_rles, im.pred_classes, im.pred_scores)
    ]


def coco_mask_ap(images: list[ImageEval], class_names: list[str], max_det: int = 300) -> dict:
    """Mask AP with COCOeval(iouType="segm"): overall and per class, AP50 and AP50-95 (AP over IoU .50:.05:.95).

    Per-class AP is COCO's own precision array averaged the way ``COCOeval.summarize`` averages it; a class
    with no ground truth gets NaN (and is left out of the overall mean, as COCO does).
    """
    nc = len(class_names)
    out = {
        "map50": 0.0,
        "map": 0.0,
        "per_class_map50": [float("nan")] * nc,
        "per_class_map": [float("nan")] * nc,
    }
    gt = build_coco_gt(images, class_names)
    results = predictions_to_results(images)
    if not results or not gt.dataset["annotations"]:
        return out
    with contextlib.redirect_stdout(io.StringIO()):
        dt = gt.loadRes(results)
        ev = COCOeval(gt, dt, iouType="segm")
        ev.params.imgIds = [im.image_id for im in images]
        ev.params.maxDets = [1, 10, max_det]
        ev.evaluate()
        ev.accumulate()
    precision = ev.eval["precision"]  # (T iou thresholds, R recall points, K classes, A areas, M maxDets)
    cat_index = {c: k for k, c in enumerate(ev.params.catIds)}
    for cls in range(nc):
        k = cat_index.get(cls + 1)
        if k is None:
            continue
        p = precision[:, :, k, 0, -1]
        if (p[0] > -1).any():
            out["per_class_map50"][cls] = float(p[0][p[0] > -1].mean())
            out["per_class_map"][cls] = float(p[p > -1].mean())
    # as COCOeval.summarize averages (its stats[0] ignores a changed maxDets, so average here)
    p = precision[:, :, :, 0, -1]
    out["map"] = float(p[p > -1].mean()) if (p > -1).any() else 0.0
    out["map50"] = float(p[0][p[0] > -1].mean()) if (p[0] > -1).any() else 0.0
    return out


def match_predictions(
    images: list[ImageEval], iou_thres: float = 0.5
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Greedy matching per image and class, predictions in descending score, each to the unmatched ground
    truth of its class with the highest mask IoU >= ``iou_thres``.

    Matching a prediction depends only on higher-scored ones, so the true-positive flags hold for any
    confidence threshold. Returns (scores, classes, is_tp) over all predictions of all images.
    """
    scores, classes, tps = [], [], []
    for im in images:
        if not im.pred_rles:
            continue
        order = np.argsort(-im.pred_scores, kind="stable")
        tp = np.zeros(len(order), bool)
        if im.gt_rles:
            ious = mask_utils.iou([im.pred_rles[i] for i in order], im.gt_rles, [0] * len(im.gt_rles))
            ious = np.asarray(ious).reshape(len(order), len(im.gt_rles))
            taken = np.zeros(len(im.gt_rles), bool)
            for r, i in enumerate(order):
                cand = np.where((im.gt_classes == im.pred_classes[i]) & ~taken, ious[r], -1.0)
                j = int(cand.argmax())
                if cand[j] >= iou_thres:
                    taken[j] = True
                    tp[r] = True
        scores.append(im.pred_scores[order])
        classes.append(im.pred_classes[order])
        tps.append(tp)
    if not scores:
        return np.zeros(0, np.float32), np.zeros(0, np.int64), np.zeros(0, bool)
    return np.concatenate(scores), np.concatenate(classes), np.concatenate(tps)


def precision_recall(
    scores: np.ndarray, classes: np.ndarray, is_tp: np.ndarray, n_gt: np.ndarray, conf: float
) -> dict:
    """Precision and recall of the predictions with score >= conf, per class and their mean over the
    classes that have ground truth (YOLOv5's convention); ``micro_*`` pools all predictions."""
    keep = scores >= conf
    nc = len(n_gt)
    tp = np.bincount(classes[keep & is_tp], minlength=nc)[:nc]
    n_pred = np.bincount(classes[keep], minlength=nc)[:nc]
    p = np.divide(tp, n_pred, out=np.zeros(nc), where=n_pred > 0)
    r = np.divide(tp, n_gt, out=np.zeros(nc), where=n_gt > 0)
    has = n_gt > 0
    return {
        "conf": float(conf),
        "precision": float(p[has].mean()) if has.any() else 0.0,
        "recall": float(r[has].mean()) if has.any() else 0.0,
        "per_class_precision": [float(v) if h else float("nan") for v, h in zip(p, has)],
        "per_class_recall": [float(v) if h else float("nan") for v, h in zip(r, has)],
        "micro_precision": float(tp.sum() / max(n_pred.sum(), 1)),
        "micro_recall": float(tp.sum() / max(n_gt.sum(), 1)),
    }


def best_f1_conf(scores: np.ndarray, classes: np.ndarray, is_tp: np.ndarray, n_gt: np.ndarray) -> float:
    """The confidence (on a 0.001 grid) that maximises the class-mean F1, as YOLOv5 picks its P and R."""
    best, best_conf = -1.0, 0.25
    for c in np.linspace(0.001, 0.999, 999):
        pr = precision_recall(scores, classes, is_tp, n_gt, c)
        p, r = np.nan_to_num(pr["per_class_precision"]), np.nan_to_num(pr["per_class_recall"])
        f1 = np.divide(2 * p * r, p + r, out=np.zeros_like(p), where=(p + r) > 0)[n_gt > 0].mean()
        if f1 > best:
            best, best_conf = f1, float(c)
    return best_conf


def evaluate(
    images: list[ImageEval], class_names: list[str], pr_conf: float | str = 0.25, max_det: int = 300
) -> dict:
    """Everything a segmentation report shows: COCO mask AP per class + P/R at ``pr_conf`` ('best_f1' picks
    the confidence of maximum class-mean F1)."""
    nc = len(class_names)
    n_gt = np.bincount(
        np.concatenate([im.gt_classes for im in images] or [np.zeros(0, int)]).astype(int), minlength=nc
    )[:nc]
    metrics = coco_mask_ap(images, class_names, max_det)
    scores, classes, is_tp = match_predictions(images, 0.5)
    conf = best_f1_conf(scores, classes, is_tp, n_gt) if pr_conf == "best_f1" else float(pr_conf)
    metrics.update(precision_recall(scores, classes, is_tp, n_gt, conf))
    metrics["n_images"] = len(images)
    metrics["n_gt"] = [int(v) for v in n_gt]
    metrics["class_names"] = list(class_names)
    return metrics
