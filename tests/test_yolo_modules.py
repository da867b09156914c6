"""YOLO-EASB building blocks: shapes, gradients, ECA kernel sizes (paper Eq. 1), BiFPNC weight normalisation
(Eq. 3), ADaFF fusion weights, the assembled network's train/eval outputs and the YOLOv5-seg loss."""

from __future__ import annotations

import math

import pytest
import torch

from training.losses import YoloSegLoss, bbox_ciou
from training.models.yolo_blocks import (
    C3,
    ECA,
    SPPF,
    SPPFCSPC,
    ADaFF,
    BiFPNCFusion,
    Conv,
    GlobalContext,
    Proto,
    eca_kernel_size,
)
from training.models.yolo_easb import YoloSeg

# GlobalContext's attention-logit bias: a softmax over positions ignores a constant added to every logit, so
# its gradient is zero by construction (numerically 0 or ~1e-9, depending on the random input).
ZERO_GRAD_BY_DESIGN = ("attn.bias",)


def _grads_flow(module: torch.nn.Module, *inputs: torch.Tensor) -> torch.Tensor:
    out = module(*inputs) if len(inputs) != 1 or not isinstance(inputs[0], list) else module(inputs[0])
    out.square().mean().backward()
    missing = [
        n
        for n, p in module.named_parameters()
        if p.requires_grad and (p.grad is None or not p.grad.abs().sum()) and not n.endswith(ZERO_GRAD_BY_DESIGN)
    ]
    assert not missing, f"no gradient reaches {missing}"
    return out


# paper Eq. 1 with gamma = 1.5, b = 1: t = (log2 C + 1) / 1.5, k = the odd integer nearest t (a tie goes up)
#   C = 64:  t = (6 + 1) / 1.5 = 4.667 -> 5
#   C = 128: t = (7 + 1) / 1.5 = 5.333 -> 5
#   C = 256: t = (8 + 1) / 1.5 = 6.000 -> 7 (tie between 5 and 7)
#   C = 512: t = (9 + 1) / 1.5 = 6.667 -> 7
@pytest.mark.parametrize("channels,k", [(64, 5), (128, 5), (256, 7), (512, 7)])
def test_eca_kernel_size_paper_eq1(channels, k):
    assert eca_kernel_size(channels, gamma=1.5, b=1.0) == k
    assert ECA(channels).conv.kernel_size == (k,)


def test_eca_kernel_size_matches_original_eca_rule_for_gamma_2():
    for c in (16, 32, 64, 128, 256, 512, 1024):  # ECA-Net: t = int(|(log2 C + b)/gamma|), +1 if even
        t = int(abs((math.log2(c) + 1) / 2))
        assert eca_kernel_size(c, gamma=2.0, b=1.0) == (t if t % 2 else t + 1)


def test_eca_reweights_channels_only():
    eca = ECA(64)
    x = torch.randn(2, 64, 8, 8, requires_grad=True)
    y = _grads_flow(eca, x)
    assert y.shape == x.shape
    w = eca.weights(x)
    assert w.shape == (2, 64, 1, 1) and (w > 0).all() and (w < 1).all()
    torch.testing.assert_close(y, x * w)


def test_yolov5_blocks_shapes_and_gradients():
    x = torch.randn(2, 16, 16, 16)
    assert _grads_flow(Conv(16, 32, 3, 2), x).shape == (2, 32, 8, 8)
    assert _grads_flow(C3(16, 32, n=2), x).shape == (2, 32, 16, 16)
    assert _grads_flow(SPPF(16, 24), x).shape == (2, 24, 16, 16)
    assert _grads_flow(Proto(16, 16, 32), x).shape == (2, 32, 32, 32)


@pytest.mark.parametrize("attention", [False, True])
def test_sppfcspc_shapes_and_gradients(attention):
    m = SPPFCSPC(32, 64, attention=attention)
    assert _grads_flow(m, torch.randn(2, 32, 10, 10)).shape == (2, 64, 10, 10)
    assert hasattr(m, "adaff") == attention and hasattr(m, "eca") == attention
    if attention:
        assert m.eca.k == eca_kernel_size(64) == 5


def test_global_context_and_adaff():
    x, r = torch.randn(2, 32, 6, 6, requires_grad=True), torch.randn(2, 32, 6, 6, requires_grad=True)
    assert _grads_flow(GlobalContext(32), x).shape == x.shape
    m = ADaFF(32)
    y = m(x, r)
    y.square().mean().backward()
    assert y.shape == x.shape and x.grad.abs().sum() > 0 and r.grad.abs().sum() > 0 and m.w.grad is not None
    w = m.fusion_weights()
    assert (w >= 0).all() and abs(float(w.detach().sum()) - 1) < 1e-3


def test_bifpnc_fusion_shapes_gradients_and_weights():
    node = BiFPNCFusion([64, 32, 32], 32, eps=1e-4)
    xs = [torch.randn(2, 64, 8, 8), torch.randn(2, 32, 8, 8), torch.randn(2, 32, 8, 8)]
    y = _grads_flow(node, xs)
    assert y.shape == (2, 64, 8, 8)  # concat(x0, y') then Conv: 2c channels
    assert node.w.grad is not None and node.w.grad.abs().sum() > 0
    # Eq. 3: after any update, even to negative raw weights, the normalised weights are >= 0 and sum to ~1
    with torch.no_grad():
        for raw in ([1.0, 1.0, 1.0], [3.0, -2.0, 0.5], [0.2, 0.0, 5.0]):
            node.w.copy_(torch.tensor(raw))
            w = node.normalised_weights()
            assert (w >= 0).all()
            assert abs(float(w.sum()) - 1) < 1e-3
            assert float(w[1]) == 0.0 or raw[1] > 0
    opt = torch.optim.SGD(node.parameters(), lr=10.0)  # big steps push raw weights anywhere
    for _ in range(3):
        opt.zero_grad()
        node(xs).mean().backward()
        opt.step()
        w = node.normalised_weights()
        assert (w >= 0).all() and float(w.detach().sum()) <= 1.0 + 1e-6


def test_bifpnc_eq4_weighted_sum():
    node = BiFPNCFusion([8, 8], 8, eps=1e-4)
    a, b = torch.randn(1, 8, 4, 4), torch.randn(1, 8, 4, 4)
    with torch.no_grad():
        node.w.copy_(torch.tensor([3.0, 1.0]))
    w = node.normalised_weights()
    torch.testing.assert_close(w, torch.tensor([3.0, 1.0]) / (4.0 + 1e-4))
    seen = {}
    node.conv.register_forward_hook(lambda mod, inp, out: seen.update(z=inp[0]))
    node([a, b])
    z = seen["z"]
    torch.testing.assert_close(z[:, :8], a)  # Eq. 6: x0 itself
    torch.testing.assert_close(z[:, 8:], torch.nn.functional.silu(w[0] * a + w[1] * b))  # Eq. 4-5


@pytest.mark.parametrize(
    "spp,neck", [("sppf", "fpn_pan"), ("e_a_sppfcspc", "bifpnc"), ("sppfcspc", "fpn_pan")]
)
def test_yoloseg_train_and_eval_outputs(spp, neck):
    torch.manual_seed(0)
    m = YoloSeg(nc=3, scale="n", spp=spp, neck=neck)
    x = torch.rand(2, 3, 96, 128)
    raw, proto = m.train()(x)
    assert [tuple(r.shape) for r in raw] == [(2, 3, 12, 16, 40), (2, 3, 6, 8, 40), (2, 3, 3, 4, 40)]
    assert proto.shape == (2, 32, 24, 32)
    pred, proto_e = m.eval()(x)
    assert pred.shape == (2, 3 * (12 * 16 + 6 * 8 + 3 * 4), 40) and proto_e.shape == (2, 32, 24, 32)
    # decode: xy = (2 sigma - 0.5 + grid) * stride, wh = (2 sigma)^2 * anchor; obj/cls sigmoid; coefficients raw
    r0 = m.head.m[0](m.neck(*m.backbone(x))[0]).view(2, 3, 40, 12, 16).permute(0, 1, 3, 4, 2)
    a, gy, gx = 1, 5, 7
    cell = r0[0, a, gy, gx]
    want_xy = (cell[:2].sigmoid() * 2 - 0.5 + torch.tensor([gx, gy])) * 8
    want_wh = (cell[2:4].sigmoid() * 2) ** 2 * m.anchors[0, a]
    row = pred[0, a * 12 * 16 + gy * 16 + gx]
    torch.testing.assert_close(row[:2], want_xy)
    torch.testing.assert_close(row[2:4], want_wh)
    torch.testing.assert_close(row[4:8], cell[4:8].sigmoid())
    torch.testing.assert_close(row[8:], cell[8:])
    assert m.anchors.shape == (3, 3, 2) and m.strides.tolist() == [8, 16, 32]


def test_yolov5n_seg_size_matches_reference():
    n = sum(p.numel() for p in YoloSeg(nc=80, scale="n", spp="sppf", neck="fpn_pan").parameters())
    s = sum(p.numel() for p in YoloSeg(nc=80, scale="s", spp="sppf", neck="fpn_pan").parameters())
    assert 1.9e6 < n < 2.1e6 and 7.4e6 < s < 7.8e6  # REFERENCE.md: ~2.0 M and ~7.6 M


def test_bad_switch_names_the_key():
    with pytest.raises(ValueError, match="model.net.spp"):
        YoloSeg(spp="spp")
    with pytest.raises(ValueError, match="model.net.neck"):
        YoloSeg(neck="bifpn")


def test_ciou_identity_and_penalty():
    b = torch.tensor([[5.0, 5.0, 2.0, 4.0]])
    torch.testing.assert_close(bbox_ciou(b, b), torch.ones(1), atol=1e-5, rtol=0)
    shifted = torch.tensor([[6.0, 5.0, 2.0, 4.0]])
    iou = 1.0 / 3.0  # overlap 1x4 of union 12
    rho2_over_c2 = 1.0 / (3.0**2 + 4.0**2)
    torch.testing.assert_close(bbox_ciou(b, shifted), torch.tensor([iou - rho2_over_c2]), atol=1e-4, rtol=0)


def test_loss_assignment_and_gradients():
    torch.manual_seed(0)
    m = YoloSeg(nc=3, scale="n").train()
    crit = YoloSegLoss(m.anchors, m.strides, nc=3, imgsz=128)
    x = torch.rand(2, 3, 128, 128)
    targets = torch.tensor([[0, 1, 0.5, 0.5, 0.25, 0.2], [1, 2, 0.3, 0.6, 0.1, 0.15]])
    masks = torch.zeros(2, 32, 32)
    masks[0, 13:19, 12:20] = 1
    masks[1, 17:22, 8:12] = 1
    raw, proto = m(x)
    tcls, tbox, indices, anch, tidx, _ = crit.build_targets(raw, targets)
    for i, (b, _a, _gj, _gi) in enumerate(indices):
        if len(b):  # anchor ratio rule: max(r, 1/r) < 4 for every match
            wh = tbox[i][:, 2:]
            r = wh / anch[i]
            assert (torch.max(r, 1 / r).max(1)[0] < 4.0).all()
            assert (tbox[i][:, :2] > -0.5).all() and (tbox[i][:, :2] < 1.5).all()  # own cell or a neighbour
    assert sum(len(t) for t in tcls) >= 3  # own cell + 2 neighbours for at least one anchor
    loss, items = crit(raw, proto, targets, masks)
    assert torch.isfinite(loss) and items.shape == (4,) and (items > 0).all()
    loss.backward()
    assert m.head.proto.cv3.conv.weight.grad.abs().sum() > 0  # the mask loss reaches the prototypes
    empty, _ = crit(*m(x), torch.zeros(0, 6), torch.zeros(0, 32, 32))
    assert torch.isfinite(empty)
