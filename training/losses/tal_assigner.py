"""Task-aligned assigner (TOOD, Feng et al. 2021; as YOLOv8 uses it): which cells learn which ground truth.

For every (ground truth g, cell n) whose centre lies inside g's box:
    t = s^alpha * u^beta        s = predicted probability of g's class at n, u = CIoU(predicted box at n, g) >= 0
Each ground truth takes its ``topk`` cells by t; a cell claimed by several keeps the one it overlaps most.
Class targets are soft: one-hot(class of g) * t / max_n(t) * max_n(u), per ground truth, so the best-aligned
cell of every object aims at its IoU and the others lower.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from training.losses.yolo_seg_loss import bbox_ciou


def xyxy_to_xywh(b: torch.Tensor) -> torch.Tensor:
    return torch.cat(((b[..., :2] + b[..., 2:]) / 2, b[..., 2:] - b[..., :2]), -1)


def ciou_xyxy(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """CIoU of matching rows of two (n, 4) xyxy tensors -> (n,)."""
    return bbox_ciou(xyxy_to_xywh(a), xyxy_to_xywh(b))


def centres_in_boxes(points: torch.Tensor, boxes: torch.Tensor, eps: float = 1e-9) -> torch.Tensor:
    """Points (N, 2) x, y and boxes (B, M, 4) xyxy -> (B, M, N) bool: the point lies strictly inside."""
    lt = points[None, None] - boxes[..., None, :2]  # (B, M, N, 2)
    rb = boxes[..., None, 2:] - points[None, None]
    return torch.cat((lt, rb), -1).amin(-1) > eps


class TaskAlignedAssigner(nn.Module):
    """``forward`` -> (target boxes (B, N, 4), target scores (B, N, nc), foreground (B, N) bool,
    assigned ground-truth index (B, N))."""

    def __init__(self, nc: int, topk: int = 10, alpha: float = 0.5, beta: float = 6.0, eps: float = 1e-9):
        super().__init__()
        self.nc, self.topk, self.alpha, self.beta, self.eps = nc, int(topk), float(alpha), float(beta), eps

    @torch.no_grad()
    def forward(
        self,
        pd_scores: torch.Tensor,  # (B, N, nc) probabilities
        pd_boxes: torch.Tensor,  # (B, N, 4) xyxy, pixels
        points: torch.Tensor,  # (N, 2) cell centres, pixels
        gt_labels: torch.Tensor,  # (B, M) long
        gt_boxes: torch.Tensor,  # (B, M, 4) xyxy, pixels
        gt_valid: torch.Tensor,  # (B, M) bool (rows past an image's object count are padding)
    ):
        b, n = pd_scores.shape[:2]
        m = gt_boxes.shape[1]
        dev = pd_scores.device
        if m == 0:
            return (
                torch.zeros_like(pd_boxes), torch.zeros_like(pd_scores),
                torch.zeros(b, n, dtype=torch.bool, device=dev), torch.zeros(b, n, dtype=torch.long, device=dev),
            )  # fmt: skip
        candidate = centres_in_boxes(points, gt_boxes) & gt_valid[..., None]  # (B, M, N)
        bi, gi, ni = candidate.nonzero(as_tuple=True)
        overlaps = torch.zeros(b, m, n, dtype=pd_boxes.dtype, device=dev)
        scores = torch.zeros_like(overlaps)
        overlaps[bi, gi, ni] = ciou_xyxy(gt_boxes[bi, gi], pd_boxes[bi, ni]).clamp(0).to(overlaps.dtype)
        scores[bi, gi, ni] = pd_scores[bi, ni, gt_labels[bi, gi]]
        align = scores.pow(self.alpha) * overlaps.pow(self.beta)  # (B, M, N)

        k = min(self.topk, n)
        top = align.topk(k, dim=-1).indices  # (B, M, k)
        is_top = torch.zeros_like(candidate).scatter_(-1, top, True)
        pos = is_top & candidate  # (B, M, N)
        claimed = pos.sum(1)  # (B, N)
        if (claimed > 1).any():  # a cell claimed by several ground truths keeps the one it overlaps most
            best = F.one_hot(overlaps.argmax(1), m).permute(0, 2, 1).bool()  # (B, M, N)
            pos = torch.where((claimed > 1)[:, None], best & candidate, pos)
            claimed = pos.sum(1)
        fg = claimed > 0
        gt_index = pos.to(torch.uint8).argmax(1)  # (B, N)
        flat = gt_index + torch.arange(b, device=dev)[:, None] * m
        target_labels = gt_labels.reshape(-1)[flat]  # (B, N)
        target_boxes = gt_boxes.reshape(-1, 4)[flat]  # (B, N, 4)
        target_scores = F.one_hot(target_labels.clamp(0, self.nc - 1), self.nc).to(pd_scores.dtype)
        align = align * pos
        norm = align * (overlaps * pos).amax(-1, keepdim=True) / (align.amax(-1, keepdim=True) + self.eps)
        target_scores = target_scores * (norm.amax(1) * fg)[..., None]
        return target_boxes, target_scores, fg, gt_index
