"""Instance-mask metrics with pycocotools: COCOeval(iouType="segm") mask AP per class, and precision/recall
at a confidence with greedy matching at mask IoU 0.5.

Inputs are COCO dicts as ``datasets.coco`` writes them: the ground truth from ``to_coco(samples, class_names)``
and the predictions from ``predictions_to_coco`` (category id = class id + 1, RLE segmentations). Everything
returned is indexed by the 0-based class id.
"""

from __future__ import annotations

import contextlib
import io

import numpy as np
from pycocotools import mask as mask_utils
from pycocotools.cocoeval import COCOeval

from datasets.coco import CATEGORY_OFFSET, load_coco


def _by_image(items: list[dict]) -> dict[int, list[dict]]:
    out: dict[int, list[dict]] = {}
    for it in items:
        out.setdefault(int(it["image_id"]), []).append(it)
    return out


def coco_mask_ap(gt: dict, results: list[dict], class_names: list[str], max_det: int = 300) -> dict:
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
    if not results or not gt["annotations"]:
        return out
    coco_gt = load_coco(gt)
    with contextlib.redirect_stdout(io.StringIO()):
        dt = coco_gt.loadRes(results)
        ev = COCOeval(coco_gt, dt, iouType="segm")
        ev.params.imgIds = [im["id"] for im in gt["images"]]
        ev.params.maxDets = [1, 10, max_det]
        ev.evaluate()
        ev.accumulate()
    precision = ev.eval["precision"]  # (T iou thresholds, R recall points, K classes, A areas, M maxDets)
    cat_index = {c: k for k, c in enumerate(ev.params.catIds)}
    for cls in range(nc):
        k = cat_index.get(cls + CATEGORY_OFFSET)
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


def match_predictions(gt: dict, results: list[dict], iou_thres: float = 0.5) -> tuple[np.ndarray, ...]:
    """Greedy matching per image and class, predictions in descending score, each to the unmatched ground
    truth of its class with the highest mask IoU >= ``iou_thres``.

    Matching a prediction depends only on higher-scored ones, so the true-positive flags hold for any
    confidence threshold. Returns (scores, classes, is_tp) over all predictions of all images.
    """
    gts, preds = _by_image(gt["annotations"]), _by_image(results)
    scores, classes, tps = [], [], []
    for image_id, dets in preds.items():
        dets = sorted(dets, key=lambda d: -d["score"])
        det_cls = np.array([d["category_id"] for d in dets])
        tp = np.zeros(len(dets), bool)
        anns = gts.get(image_id, [])
        if anns:
            ann_cls = np.array([a["category_id"] for a in anns])
            ious = mask_utils.iou(
                [d["segmentation"] for d in dets], [a["segmentation"] for a in anns], [0] * len(anns)
            )
            ious = np.asarray(ious).reshape(len(dets), len(anns))
            taken = np.zeros(len(anns), bool)
            for r in range(len(dets)):
                cand = np.where((ann_cls == det_cls[r]) & ~taken, ious[r], -1.0)
                j = int(cand.argmax())
                if cand[j] >= iou_thres:
                    taken[j] = True
                    tp[r] = True
        scores.append(np.array([d["score"] for d in dets], np.float32))
        classes.append(det_cls - CATEGORY_OFFSET)
        tps.append(tp)
    if not scores:
        return np.zeros(0, np.float32), np.zeros(0, np.int64), np.zeros(0, bool)
    return np.concatenate(scores), np.concatenate(classes).astype(np.int64), np.concatenate(tps)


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
    gt: dict, results: list[dict], class_names: list[str], pr_conf: float | str = 0.25, max_det: int = 300
) -> dict:
    """Everything a segmentation report shows: COCO mask AP per class + P/R at ``pr_conf`` ('best_f1' picks
    the confidence of maximum class-mean F1)."""
    nc = len(class_names)
    ann_cls = np.array([a["category_id"] - CATEGORY_OFFSET for a in gt["annotations"]], np.int64)
    n_gt = np.bincount(ann_cls, minlength=nc)[:nc]
    metrics = coco_mask_ap(gt, results, class_names, max_det)
    scores, classes, is_tp = match_predictions(gt, results, 0.5)
    conf = best_f1_conf(scores, classes, is_tp, n_gt) if pr_conf == "best_f1" else float(pr_conf)
    metrics.update(precision_recall(scores, classes, is_tp, n_gt, conf))
    metrics["n_images"] = len(gt["images"])
    metrics["n_gt"] = [int(v) for v in n_gt]
    metrics["class_names"] = list(class_names)
    return metrics
