"""The two detection heads (``model.net.head=anchor|anchor_free``): assigner, DFL, loss, NMS, training runs."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from hydra.core.hydra_config import HydraConfig
from omegaconf import open_dict

from inference.segmentation_post import non_max_suppression
from tests.test_seg_training import compose_cfg, make_tiny_scenes
from training.losses.tal_assigner import TaskAlignedAssigner
from training.losses.yolo_af_seg_loss import AnchorFreeSegLoss, dfl_loss, pad_targets
from training.models.yolo_easb import YoloSeg
from training.models.yolo_head_af import dfl_expectation, make_anchor_points


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    return make_tiny_scenes(tmp_path_factory.mktemp("heads") / "tiny")


def test_anchor_points_and_dfl_decode():
    pts, stride = make_anchor_points([(2, 3), (1, 1)], [8.0, 16.0])
    assert pts.tolist()[:4] == [[0.5, 0.5], [1.5, 0.5], [2.5, 0.5], [0.5, 1.5]] and pts.tolist()[-1] == [
        0.5,
        0.5,
    ]
    assert stride[:, 0].tolist() == [8.0] * 6 + [16.0]
    logits = torch.full((1, 4 * 16), -30.0)
    for side, bin_ in enumerate((2, 5, 0, 15)):
        logits[0, side * 16 + bin_] = 30.0  # one-hot distributions decode to their bin
    assert torch.allclose(dfl_expectation(logits, 16), torch.tensor([[2.0, 5.0, 0.0, 15.0]]))


def test_dfl_loss_is_the_two_bin_cross_entropy():
    logits = torch.randn(3, 16)
    ce = torch.nn.functional.cross_entropy
    at_integer = dfl_loss(logits, torch.tensor([4.0, 4.0, 4.0]))
    assert torch.allclose(at_integer, ce(logits, torch.tensor([4, 4, 4]), reduction="none"))
    half = dfl_loss(logits[:1], torch.tensor([4.5]))
    expected = 0.5 * ce(logits[:1], torch.tensor([4]), reduction="none") + 0.5 * ce(
        logits[:1], torch.tensor([5]), reduction="none"
    )
    assert torch.allclose(half, expected)


def test_task_aligned_assigner_topk_centres_and_conflicts():
    """One row of 8 cells (stride 1 px); GT A covers cells 0-4, GT B cells 3-7 (overlap 3-4)."""
    points = torch.tensor([[i + 0.5, 0.5] for i in range(8)])
    gt = torch.tensor([[[0.0, 0.0, 5.0, 1.0], [3.0, 0.0, 8.0, 1.0]]])
    # predicted boxes: cells 3, 4 predict B's box exactly, every other cell predicts A's
    pd = torch.stack([gt[0, 1] if i in (3, 4) else gt[0, 0] for i in range(8)])[None]
    scores = torch.full((1, 8, 3), 0.5)
    assigner = TaskAlignedAssigner(nc=3, topk=3, alpha=0.5, beta=6.0)
    t_boxes, t_scores, fg, idx = assigner(
        scores, pd, points, torch.tensor([[1, 2]]), gt, torch.tensor([[True, True]])
    )
    # A: best aligned cells among its centres 0-4 are 0, 1, 2 (exact box); B: 3, 4 exact plus one of 5-7
    assert fg[0].tolist()[:5] == [True] * 5 and fg[0, 5:].sum() == 1
    assert idx[0, :3].tolist() == [0, 0, 0] and idx[0, 3:5].tolist() == [1, 1]
    assert torch.equal(t_boxes[0, 3], gt[0, 1]) and torch.equal(t_boxes[0, 0], gt[0, 0])
    # soft class targets on the right class only; the best-aligned cell of each object aims at its IoU (1)
    assert (t_scores[0, :3, 1] > 0).all() and (t_scores[0, :3, [0, 2]] == 0).all()
    assert t_scores[0, 0, 1] == pytest.approx(1.0) and t_scores[0, 3, 2] == pytest.approx(1.0)
    assert (t_scores[0, ~fg[0]] == 0).all()
    # no ground truth at all: nothing is foreground
    _, s0, fg0, _ = assigner(
        scores, pd, points, torch.zeros(1, 0, dtype=torch.long), gt[:, :0], gt[:, :0, 0] > 0
    )
    assert not fg0.any() and s0.sum() == 0


def test_pad_targets_groups_rows_per_image():
    t = torch.tensor([[1, 3, 0.5, 0.5, 0.5, 0.5], [0, 2, 0.25, 0.25, 0.5, 0.5], [1, 4, 0.5, 0.5, 1.0, 1.0]])
    labels, boxes, valid, rows = pad_targets(t, 3, (64, 32))
    assert labels.tolist() == [[2, 0], [3, 4], [0, 0]] and valid.tolist() == [[1, 0], [1, 1], [0, 0]]
    assert rows.tolist()[1] == [0, 2] and rows[0, 0] == 1
    assert boxes[1, 0].tolist() == [8.0, 16.0, 24.0, 48.0]  # xywh normalised -> xyxy pixels (W 32, H 64)


def test_anchor_free_loss_overfits_one_batch():
    torch.manual_seed(0)
    net = YoloSeg(nc=3, head="anchor_free", spp="e_a_sppfcspc", neck="bifpnc", bias_init_imgsz=128)
    crit = AnchorFreeSegLoss(net.strides, 3, 32)
    x = torch.rand(2, 3, 128, 128)
    t = torch.tensor([[0, 1, 0.3, 0.3, 0.25, 0.2], [0, 2, 0.7, 0.6, 0.3, 0.25], [1, 0, 0.5, 0.5, 0.4, 0.4]])
    masks = torch.zeros(3, 32, 32)
    masks[0, 6:13, 6:14], masks[1, 16:23, 18:27], masks[2, 10:22, 10:22] = 1, 1, 1
    opt = torch.optim.Adam(net.parameters(), 2e-3)
    losses = []
    for _ in range(15):
        loss, items = crit(*net(x), t, masks)
        opt.zero_grad()
        loss.backward()
        opt.step()
        losses.append(float(loss.detach()))
    assert np.isfinite(losses).all() and items.shape == (4,)
    assert np.mean(losses[-3:]) < 0.6 * np.mean(losses[:3]), losses


def test_nms_without_objectness_scores_by_class():
    nc, nm = 3, 2
    rows = np.zeros((1, 3, 4 + nc + nm), np.float32)
    rows[0, :, :4] = [[50, 50, 20, 20], [51, 50, 20, 20], [150, 50, 20, 20]]
    rows[0, :, 4:7] = [[0.9, 0.1, 0.0], [0.8, 0.0, 0.0], [0.0, 0.0, 0.3]]
    det = non_max_suppression(rows, 0.25, 0.45, 300, nm=nm, objectness=False)[0]
    assert det[:, 4].tolist() == pytest.approx([0.9, 0.3]) and det[:, 5].tolist() == [0, 2]
    # the same rows with an objectness column of 1 give the same detections through the YOLOv5 path
    with_obj = np.concatenate([rows[..., :4], np.ones((1, 3, 1), np.float32), rows[..., 4:]], -1)
    np.testing.assert_array_equal(non_max_suppression(with_obj, 0.25, 0.45, 300, nm=nm)[0], det)


@pytest.mark.parametrize(
    "model,head", [("yolo_easb", "anchor"), ("yolo_easb", "anchor_free"), ("yolov5_seg", "anchor_free")]
)
def test_fast_dev_run_each_head(tiny, tmp_path, model, head):
    from training.train import train

    cfg = compose_cfg(
        [f"model={model}", "experiment=seg_smoke", f"data.root={tiny}", "data.imgsz=128", f"model.net.head={head}",
         f"hydra.run.dir={tmp_path}", "+trainer.fast_dev_run=true", "logger=csv"]
    )  # fmt: skip
    HydraConfig.instance().set_config(cfg)
    with open_dict(cfg):
        cfg.paths.output_dir = str(tmp_path)
    metrics = train(cfg)
    names = ("box", "seg", "cls", "dfl") if head == "anchor_free" else ("box", "seg", "obj", "cls")
    assert all(np.isfinite(metrics[f"train/{n}_loss_step"]) for n in names)
    assert 0.0 <= metrics["val/mask_map50"] <= 1.0


def test_unknown_head_names_the_key():
    with pytest.raises(ValueError, match="model.net.head='yolo': choose one of anchor, anchor_free"):
        YoloSeg(head="yolo")
