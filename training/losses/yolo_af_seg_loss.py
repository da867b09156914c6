"""Loss of the anchor-free decoupled head (the YOLOv8-seg recipe): BCE class, CIoU + DFL box, mask BCE.

Cells are assigned by ``TaskAlignedAssigner`` (topk 10, alpha 0.5, beta 6). With soft class targets t
(B, N, nc) and their total T = max(sum t, 1):
    cls  = BCE(class logits, t).sum() / T
    box  = sum_fg (1 - CIoU(pred, gt)) * w / T              w = sum_c t of the cell
    dfl  = sum_fg DFL(pred distribution, gt distances) * w / T  (distances in stride units, < reg_max - 1)
    seg  = mean over fg cells of BCE(coef @ proto, GT mask) cropped to the GT box / normalised box area
    loss = (7.5 box + 0.5 cls + 1.5 dfl + 7.5 seg) * batch_size    (YOLOv8 gains; seg uses the box gain)
Targets are the rows ``[image_index, class, x, y, w, h]`` (normalised xywh) of ``datasets.seg_data.collate_seg``;
``masks`` holds one GT mask per row at prototype resolution.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from training.losses.tal_assigner import TaskAlignedAssigner, ciou_xyxy
from training.losses.yolo_seg_loss import crop_mask
from training.models.yolo_head_af import dfl_expectation, dist_to_xyxy, make_anchor_points


def dfl_loss(logits: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """Distribution focal loss: (n, reg_max) logits, (n,) continuous target bins -> (n,) cross-entropy to the
    two neighbouring bins, weighted by closeness (Li et al., Generalized Focal Loss)."""
    left = target.long()
    w_right = target - left
    return (
        F.cross_entropy(logits, left, reduction="none") * (1 - w_right)
        + F.cross_entropy(logits, left + 1, reduction="none") * w_right
    )


def pad_targets(targets: torch.Tensor, bs: int, hw: tuple[int, int]):
    """(nt, 6) rows -> labels (B, M), boxes (B, M, 4) xyxy pixels, valid (B, M), row index (B, M)."""
    dev = targets.device
    img = targets[:, 0].long()
    counts = (
        torch.bincount(img, minlength=bs) if len(targets) else torch.zeros(bs, dtype=torch.long, device=dev)
    )
    m = int(counts.max()) if len(targets) else 0
    labels = torch.zeros(bs, m, dtype=torch.long, device=dev)
    boxes = torch.zeros(bs, m, 4, device=dev)
    rows = torch.zeros(bs, m, dtype=torch.long, device=dev)
    valid = torch.zeros(bs, m, dtype=torch.bool, device=dev)
    if m:
        order = torch.argsort(img, stable=True)
        starts = torch.cumsum(counts, 0) - counts
        slot = torch.arange(len(targets), device=dev) - starts[img[order]]
        h, w = hw
        xywh = targets[order, 2:6] * torch.tensor([w, h, w, h], device=dev, dtype=targets.dtype)
        xyxy = torch.cat((xywh[:, :2] - xywh[:, 2:] / 2, xywh[:, :2] + xywh[:, 2:] / 2), 1)
        labels[img[order], slot] = targets[order, 1].long()
        boxes[img[order], slot] = xyxy
        rows[img[order], slot] = order
        valid[img[order], slot] = True
    return labels, boxes, valid, rows


class AnchorFreeSegLoss(nn.Module):
    """``forward(raw, coefs, proto, targets, masks)`` -> (loss * batch_size, detached [box, seg, cls, dfl])."""

    item_names = ("box", "seg", "cls", "dfl")

    def __init__(
        self,
        strides: torch.Tensor,
        nc: int,
        nm: int = 32,
        reg_max: int = 16,
        box: float = 7.5,
        cls: float = 0.5,
        dfl: float = 1.5,
        topk: int = 10,
        alpha: float = 0.5,
        beta: float = 6.0,
    ):
        super().__init__()
        self.strides = [float(s) for s in strides]
        self.nc, self.nm, self.reg_max = nc, nm, int(reg_max)
        self.gains = {"box": float(box), "cls": float(cls), "dfl": float(dfl)}
        self.assigner = TaskAlignedAssigner(nc, topk, alpha, beta)

    def forward(self, raw, coefs, proto, targets, masks):
        bs = raw[0].shape[0]
        shapes = [tuple(r.shape[2:]) for r in raw]
        in_hw = (shapes[0][0] * self.strides[0], shapes[0][1] * self.strides[0])
        points, stride = make_anchor_points(shapes, self.strides, raw[0].dtype, raw[0].device)  # grid units
        flat = torch.cat([r.view(bs, 4 * self.reg_max + self.nc, -1) for r in raw], 2).transpose(1, 2)
        dist, cls_logits = flat.split((4 * self.reg_max, self.nc), 2)  # (B, N, 4R), (B, N, nc)
        pd_boxes = dist_to_xyxy(points, dfl_expectation(dist, self.reg_max))  # (B, N, 4), grid units
        labels, gt_boxes, valid, rows = pad_targets(targets, bs, in_hw)
        t_boxes, t_scores, fg, gt_index = self.assigner(
            cls_logits.detach().sigmoid(),
            pd_boxes.detach() * stride,
            points * stride,
            labels,
            gt_boxes,
            valid,
        )
        total = t_scores.sum().clamp_min(1.0)
        lcls = F.binary_cross_entropy_with_logits(cls_logits, t_scores, reduction="sum") / total
        zero = cls_logits.sum() * 0.0
        lbox = ldfl = lseg = zero
        if fg.any():
            weight = t_scores.sum(-1)[fg]  # (n_fg,)
            t_grid = t_boxes / stride  # (B, N, 4) grid units
            lbox = ((1.0 - ciou_xyxy(pd_boxes[fg], t_grid[fg])) * weight).sum() / total
            pts = points.expand(bs, -1, -1)[fg]  # (n_fg, 2)
            t_ltrb = torch.cat((pts - t_grid[fg][:, :2], t_grid[fg][:, 2:] - pts), 1)
            t_ltrb = t_ltrb.clamp(0, self.reg_max - 1 - 0.01)
            d = dfl_loss(dist[fg].reshape(-1, self.reg_max), t_ltrb.reshape(-1)).view(-1, 4).mean(1)
            ldfl = (d * weight).sum() / total
            lseg = self.mask_loss(coefs, proto, fg, gt_index, rows, t_boxes, masks, in_hw)
        g = self.gains
        items = torch.stack((lbox * g["box"], lseg * g["box"], lcls * g["cls"], ldfl * g["dfl"]))
        return items.sum() * bs, items.detach()

    def mask_loss(self, coefs, proto, fg, gt_index, rows, t_boxes, masks, in_hw) -> torch.Tensor:
        """Per image: logits = coef @ proto of its foreground cells, BCE against the assigned GT masks, cropped
        to the GT box and divided by the box's normalised area; mean over all foreground cells."""
        nm, mh, mw = proto.shape[1:]
        scale = torch.tensor([mw / in_hw[1], mh / in_hw[0]] * 2, device=proto.device, dtype=proto.dtype)
        total = proto.new_zeros(())
        for b in range(proto.shape[0]):
            sel = fg[b]
            if not sel.any():
                continue
            gt = masks[rows[b, gt_index[b, sel]]]  # (n, mh, mw)
            logits = (coefs[b][:, sel].T @ proto[b].view(nm, -1)).view(-1, mh, mw)
            box = t_boxes[b, sel] * scale  # (n, 4) xyxy, proto pixels
            area = ((box[:, 2:] - box[:, :2]).prod(1) / (mh * mw)).clamp_min(1e-9)
            bce = F.binary_cross_entropy_with_logits(logits, gt, reduction="none")
            total = total + (crop_mask(bce, box).mean(dim=(1, 2)) / area).sum()
        return total / fg.sum()
