"""Focal loss against hand-computed values, the Cornell rectangle metric on hand-made cases, decoding."""

import math

import numpy as np
import pytest
import torch
import torch.nn.functional as F

from datasets.grasp_maps import GraspLabel, angle_bin, render_aga_maps
from evaluation.grasp_metrics import angle_diff, polygon_iou, rectangle_correct
from inference.grasp_decode import GraspRect, decode_aga, decode_grconv
from training.losses.grasp_loss import AGALoss, focal_loss, sample_at


def test_focal_loss_matches_the_paper_equation_by_hand():
    logits = torch.tensor([0.0, math.log(3.0), math.log(3.0)])
    target = torch.tensor([1.0, 0.0, 1.0])
    fl = focal_loss(logits, target, alpha=0.25, gamma=2.0)
    # y=1, p=0.5: 0.25 * 0.5^2 * ln 2;  y=0, p=0.75 (p_t=0.25): 0.75 * 0.75^2 * ln 4;  y=1, p=0.75: 0.25*0.25^2*ln(4/3)
    expected = [0.25 * 0.25 * math.log(2), 0.75 * 0.5625 * math.log(4), 0.25 * 0.0625 * math.log(4 / 3)]
    assert fl.tolist() == pytest.approx(expected, rel=1e-6)
    # gamma = 0 and alpha = 0.5 is half the BCE
    bce = F.binary_cross_entropy_with_logits(logits, target, reduction="none")
    assert focal_loss(logits, target, 0.5, 0.0).tolist() == pytest.approx((0.5 * bce).tolist(), rel=1e-6)


def test_angle_logits_are_sampled_exactly_as_upsampled():
    m = torch.randn(2, 7, 10, 12)
    up = F.interpolate(m, size=(20, 24), mode="bilinear", align_corners=False)
    b, y, x = torch.tensor([0, 1, 1, 0]), torch.tensor([0, 19, 7, 3]), torch.tensor([0, 23, 11, 5])
    assert torch.allclose(sample_at(m, b, y, x, (20, 24)), up[b, :, y, x], atol=1e-6)


def test_aga_loss_focal_and_bce_and_no_positive_batch():
    g = GraspLabel(16.0, 16.0, 0.5, 20.0, 8.0)
    maps = render_aga_maps([g], (32, 32))
    batch = {k: torch.from_numpy(v)[None] for k, v in maps.items()}
    conf, angle, width = torch.zeros(1, 1, 32, 32), torch.zeros(1, 120, 16, 16), torch.zeros(1, 1, 32, 32)
    for kind in ("focal", "bce"):
        loss, items = AGALoss(kind)(conf, angle, width, batch)
        assert torch.isfinite(loss) and items["angle"] > 0 and items["width"] > 0
    empty = {k: torch.zeros_like(v) for k, v in batch.items()}
    loss, items = AGALoss("focal")(conf, angle, width, empty)
    assert torch.isfinite(loss) and items["angle"] == 0


def test_angle_difference_wraps_mod_pi():
    assert angle_diff(math.radians(179), math.radians(1)) == pytest.approx(math.radians(2))
    assert angle_diff(0.0, math.pi) == pytest.approx(0.0)
    assert angle_diff(math.radians(10), math.radians(350), 2 * math.pi) == pytest.approx(math.radians(20))


def test_polygon_iou_by_rasterisation():
    a = np.array([[0, 0], [10, 0], [10, 10], [0, 10]], float)
    assert polygon_iou(a, a) == pytest.approx(1.0)
    assert polygon_iou(a, a + [5, 0]) == pytest.approx(50 / 150, abs=0.02)
    assert polygon_iou(a, a + [20, 0]) == 0.0


@pytest.mark.parametrize(
    "pred_deg,dx,dy,mode,ok",
    [
        (0, 0, 0, "symmetric", True),
        (29, 0, 0, "symmetric", True),
        (31, 0, 0, "symmetric", False),
        (178, 0, 0, "symmetric", True),  # 2 deg from 0 modulo pi
        (90, 0, 0, "symmetric", False),
        (90, 0, 0, "unconstrained", True),  # any angle fits an upright bottle cap
        (0, 18, 0, "symmetric", True),  # along the 40 px length: IoU 22 / 58 = 0.38
        (0, 30, 0, "symmetric", False),  # IoU 10 / 70 = 0.14
        (0, 0, 14, "symmetric", False),  # across the 20 px height: IoU 6 / 34 = 0.18
    ],
)
def test_rectangle_metric_cases(pred_deg, dx, dy, mode, ok):
    gt = GraspLabel(50.0, 50.0, 0.0, 40.0, 20.0, mode)
    pred = GraspRect(50.0 + dx, 50.0 + dy, math.radians(pred_deg) % math.pi, 40.0, 20.0, 1.0)
    assert rectangle_correct(pred, [gt]) is ok


def test_rectangle_metric_takes_any_positive():
    gts = [GraspLabel(20.0, 20.0, 0.0, 30.0, 10.0), GraspLabel(80.0, 80.0, 1.0, 30.0, 10.0)]
    assert rectangle_correct(GraspRect(80.0, 80.0, 1.1, 30.0, 12.0, 1.0), gts)
    assert not rectangle_correct(GraspRect(50.0, 50.0, 1.0, 30.0, 12.0, 1.0), gts)


def test_decode_aga_best_peak_angle_bin_and_width():
    conf = np.zeros((64, 64), np.float32)
    conf[40, 20] = 1.0
    conf[10, 50] = 0.6
    angle = np.full((120, 32, 32), -5.0, np.float32)
    k = angle_bin(2.0)
    angle[k] = 5.0  # stride-2 logits, every pixel says bin k
    width = np.full((64, 64), 0.2, np.float32)
    (r,) = decode_aga(conf, angle, width, top_k=1)
    assert (r.cx, r.cy) == (20.0, 40.0)
    assert r.angle == pytest.approx((k + 0.5) * math.pi / 60 % math.pi)
    assert r.width == pytest.approx(40.0) and r.height == pytest.approx(20.0)
    rs = decode_aga(conf, angle, width, top_k=2, min_distance=5, threshold=0.01)
    assert [(p.cx, p.cy) for p in rs] == [(20.0, 40.0), (50.0, 10.0)]


def test_decode_grconv_angle_from_cos_sin():
    q = np.zeros((48, 48), np.float32)
    q[24, 24] = 1.0
    theta = 2.5
    cos, sin = np.full_like(q, math.cos(2 * theta)), np.full_like(q, math.sin(2 * theta))
    (r,) = decode_grconv(q, cos, sin, np.full_like(q, 0.2))
    assert r.angle == pytest.approx(theta % math.pi, abs=1e-4) and r.width == pytest.approx(30.0)


def test_wrong_top1_grasps_are_named_by_the_label_they_match():
    """report=grasp: a wrong top-1 grasp that coincides with a labelled but blocked grasp is counted as such."""
    from evaluation.reports.grasp import Target, negative_kind, wrong_kind

    blocked = {"on_top": True, "collision_free": False}
    under = {"on_top": False, "collision_free": True}
    assert negative_kind(blocked) == "on top, a finger blocked by a neighbour"
    assert negative_kind(under) == "under another drug"
    pos = GraspLabel(100, 100, 0.0, 40, 20, "symmetric")
    neg = GraspLabel(160, 100, 0.0, 40, 20, "symmetric")
    t = Target(None, 1, "Amo", np.zeros((4, 4), bool), [pos], 2, [(neg, negative_kind(blocked))])
    assert wrong_kind(GraspRect(161, 101, 0.05, 40, 20, 1.0), t) == "on top, a finger blocked by a neighbour"
    assert wrong_kind(GraspRect(300, 300, 0.0, 40, 20, 1.0), t) == "matches no labelled grasp"
