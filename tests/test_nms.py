"""Class-aware NMS of inference.segmentation_post against a brute-force reference."""

import numpy as np
import pytest

from inference.segmentation_post import nms_numpy, nms_opencv, non_max_suppression, xywh2xyxy

NM = 32


def iou_scalar(a, b) -> float:
    iw = max(0.0, min(a[2], b[2]) - max(a[0], b[0]))
    ih = max(0.0, min(a[3], b[3]) - max(a[1], b[1]))
    inter = iw * ih
    union = (a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter
    return inter / union if union > 0 else 0.0


def reference_nms(pred_row: np.ndarray, conf_thres: float, iou_thres: float, max_det: int, agnostic=False):
    """The definition, one box at a time: best class, score obj*cls, greedy by score within a class."""
    nc = pred_row.shape[1] - 5 - NM
    cands = []
    for row in pred_row:
        if row[4] <= conf_thres:
            continue
        scores = [row[4] * row[5 + c] for c in range(nc)]
        c = int(np.argmax(scores))
        if scores[c] <= conf_thres:
            continue
        x, y, w, h = row[:4]
        cands.append(([x - w / 2, y - h / 2, x + w / 2, y + h / 2], scores[c], c, row[5 + nc :]))
    cands.sort(key=lambda t: -t[1])
    kept = []
    for box, score, c, coef in cands:
        if all(iou_scalar(box, k[0]) <= iou_thres for k in kept if agnostic or k[2] == c):
            kept.append((box, score, c, coef))
    return kept[:max_det]


def random_pred(rng, n=300, nc=10, batch=1, size=320.0):
    xy = rng.uniform(0, size, (batch, n, 2))
    wh = rng.uniform(4, 90, (batch, n, 2))
    obj = rng.uniform(0, 1, (batch, n, 1))
    cls = rng.uniform(0, 1, (batch, n, nc))
    coef = rng.normal(0, 1, (batch, n, NM))
    return np.concatenate([xy, wh, obj, cls, coef], -1).astype(np.float32)


@pytest.mark.parametrize("agnostic", [False, True])
@pytest.mark.parametrize("seed", range(6))
def test_matches_brute_force_reference(seed, agnostic):
    rng = np.random.default_rng(seed)
    pred = random_pred(rng, n=int(rng.integers(20, 400)), nc=int(rng.integers(1, 11)), batch=2)
    conf, iou, max_det = [(0.001, 0.6, 300), (0.25, 0.45, 300), (0.1, 0.3, 7)][seed % 3]
    out = non_max_suppression(pred, conf, iou, max_det, agnostic=agnostic)
    assert len(out) == 2
    for det, row in zip(out, pred):
        ref = reference_nms(row, conf, iou, max_det, agnostic)
        assert det.shape == (len(ref), 6 + NM)
        np.testing.assert_allclose(det[:, :4], np.array([r[0] for r in ref]).reshape(-1, 4), atol=1e-3)
        np.testing.assert_allclose(det[:, 4], [r[1] for r in ref], rtol=1e-5)
        np.testing.assert_array_equal(det[:, 5].astype(int), [r[2] for r in ref])
        np.testing.assert_allclose(det[:, 6:], np.array([r[3] for r in ref]).reshape(-1, NM), rtol=1e-6)


def test_backends_agree():
    rng = np.random.default_rng(11)
    for _ in range(20):
        n = int(rng.integers(1, 500))
        xy = rng.uniform(0, 300, (n, 2))
        boxes = np.concatenate([xy, xy + rng.uniform(1, 80, (n, 2))], 1)
        scores = rng.uniform(0.01, 1, n)
        np.testing.assert_array_equal(nms_opencv(boxes, scores, 0.5), nms_numpy(boxes, scores, 0.5))
    pred = random_pred(rng, n=400)
    for a, b in zip(non_max_suppression(pred, backend="opencv"), non_max_suppression(pred, backend="numpy")):
        np.testing.assert_array_equal(a, b)


def test_class_aware_keeps_overlapping_boxes_of_other_classes():
    # two identical boxes, different classes, plus a lower-scored duplicate of class 0
    nc = 3
    rows = np.zeros((3, 5 + nc + NM), np.float32)
    rows[:, :4] = [100, 100, 40, 40]
    rows[:, 4] = [0.9, 0.8, 0.7]
    rows[0, 5 + 0] = rows[1, 5 + 1] = rows[2, 5 + 0] = 1.0
    det = non_max_suppression(rows[None], 0.25, 0.45, 300)[0]
    assert sorted(det[:, 5].astype(int).tolist()) == [0, 1]
    assert non_max_suppression(rows[None], 0.25, 0.45, 300, agnostic=True)[0].shape[0] == 1
    only1 = non_max_suppression(rows[None], 0.25, 0.45, 300, classes=[1])[0]
    assert only1[:, 5].tolist() == [1.0]


def test_score_is_obj_times_cls_and_threshold_applies_to_it():
    nc = 2
    rows = np.zeros((2, 5 + nc + NM), np.float32)
    rows[0, :4] = [50, 50, 10, 10]
    rows[1, :4] = [200, 200, 10, 10]
    rows[:, 4] = [0.5, 0.9]
    rows[0, 5:7] = [0.6, 0.1]  # score 0.30 > 0.25
    rows[1, 5:7] = [0.1, 0.2]  # score 0.18 < 0.25 even though obj is 0.9
    det = non_max_suppression(rows[None], 0.25, 0.45, 300)[0]
    assert det.shape[0] == 1
    assert det[0, 4] == pytest.approx(0.30, abs=1e-6)
    np.testing.assert_allclose(det[0, :4], xywh2xyxy(rows[0, :4]))


def test_multi_label_and_empty():
    nc = 2
    rows = np.zeros((1, 5 + nc + NM), np.float32)
    rows[0, :5] = [50, 50, 10, 10, 1.0]
    rows[0, 5:7] = [0.9, 0.8]
    assert non_max_suppression(rows[None], 0.25, 0.45, 300, multi_label=True)[0].shape[0] == 2
    assert non_max_suppression(rows[None], 0.25, 0.45, 300)[0].shape[0] == 1
    empty = non_max_suppression(np.zeros((1, 0, 5 + nc + NM), np.float32))[0]
    assert empty.shape == (0, 6 + NM)
    with pytest.raises(ValueError, match="channels"):
        non_max_suppression(np.zeros((1, 4, 30), np.float32))
