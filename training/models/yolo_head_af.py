"""Anchor-free decoupled segmentation head (the YOLOv8-seg design), beside YOLOv5's anchor head.

Per level l (strides 8, 16, 32) three separate branches, each Conv3x3 -> Conv3x3 -> Conv1x1:
  box   -> 4 * reg_max logits: a discrete distribution (DFL) over the distances left, top, right, bottom from
           the cell centre to the box sides, in stride units, bins 0 .. reg_max - 1;
  class -> nc logits (no objectness: the class score is the detection score);
  mask  -> nm mask coefficients, combined with the shared prototypes (``Proto`` on P3, 1/4 of the input).

Forward, training mode: (raw: list of (B, 4*reg_max + nc, H_l, W_l), coefs (B, nm, N), proto (B, nm, H/4, W/4)),
N = sum_l H_l * W_l, levels flattened row-major in order P3, P4, P5.
Forward, eval/export: (pred (B, N, 4 + nc + nm): xywh in input pixels, class probabilities (sigmoid), raw mask
coefficients; proto). ``inference.segmentation_post.non_max_suppression(..., objectness=False)`` reads it.
"""

from __future__ import annotations

import math

import torch
from torch import nn

from training.models.yolo_blocks import Conv, Proto


def make_anchor_points(
    shapes: list[tuple[int, int]], strides: list[float], dtype=torch.float32, device=None
) -> tuple[torch.Tensor, torch.Tensor]:
    """Cell centres in grid units, (N, 2) as (x, y) + 0.5, and the stride of each, (N, 1)."""
    points, stride_col = [], []
    for (h, w), s in zip(shapes, strides):
        ys = torch.arange(h, dtype=dtype, device=device) + 0.5
        xs = torch.arange(w, dtype=dtype, device=device) + 0.5
        gy, gx = torch.meshgrid(ys, xs, indexing="ij")
        points.append(torch.stack((gx, gy), -1).view(-1, 2))
        stride_col.append(torch.full((h * w, 1), float(s), dtype=dtype, device=device))
    return torch.cat(points), torch.cat(stride_col)


def dfl_expectation(logits: torch.Tensor, reg_max: int) -> torch.Tensor:
    """(B, 4*reg_max, N) or (..., 4*reg_max) last-dim logits -> expected distances (..., 4), in bins."""
    bins = torch.arange(reg_max, dtype=logits.dtype, device=logits.device)
    return (logits.unflatten(-1, (4, reg_max)).softmax(-1) * bins).sum(-1)


def dist_to_xyxy(points: torch.Tensor, ltrb: torch.Tensor) -> torch.Tensor:
    """Cell centres (..., 2) and distances (..., 4) -> boxes (..., 4) x1, y1, x2, y2 (same units)."""
    lt, rb = ltrb[..., :2], ltrb[..., 2:]
    return torch.cat((points - lt, points + rb), -1)


def _branch(c_in: int, c_mid: int, c_out: int) -> nn.Sequential:
    return nn.Sequential(Conv(c_in, c_mid, 3), Conv(c_mid, c_mid, 3), nn.Conv2d(c_mid, c_out, 1))


class DecoupledSegmentHead(nn.Module):
    """Anchor-free decoupled head with DFL box regression and mask prototypes (see the module docstring).

    Branch widths follow YOLOv8: box max(16, c3/4, 4*reg_max), class max(c3, min(nc, 100)), mask max(c3/4, nm),
    c3 = the channels of P3.
    """

    def __init__(self, nc: int, channels: tuple[int, ...], npr: int, nm: int, strides, reg_max: int = 16):
        super().__init__()
        self.nc, self.nm, self.reg_max, self.nl = nc, nm, int(reg_max), len(channels)
        self.no = 4 * self.reg_max + nc  # raw channels per cell (box distribution + classes)
        self.register_buffer("strides", torch.tensor(strides, dtype=torch.float32))
        self.stride_values = tuple(float(x) for x in strides)  # Python constants for tracing / export
        c_box = max(16, channels[0] // 4, 4 * self.reg_max)
        c_cls = max(channels[0], min(nc, 100))
        c_mask = max(channels[0] // 4, nm)
        self.box = nn.ModuleList(_branch(c, c_box, 4 * self.reg_max) for c in channels)
        self.cls = nn.ModuleList(_branch(c, c_cls, nc) for c in channels)
        self.mask = nn.ModuleList(_branch(c, c_mask, nm) for c in channels)
        self.proto = Proto(channels[0], npr, nm)

    def init_biases(self, imgsz: int = 640) -> None:
        """YOLOv8 prior: box logits 1.0 (flat distribution); class log(5 / nc / (imgsz/s)^2) (~5 objects)."""
        with torch.no_grad():
            for box, cls, s in zip(self.box, self.cls, self.stride_values):
                box[-1].bias.fill_(1.0)
                cls[-1].bias.fill_(math.log(5 / self.nc / (imgsz / s) ** 2))

    def forward(self, feats):
        proto = self.proto(feats[0])  # (B, nm, H/4, W/4)
        raw = [torch.cat((self.box[i](x), self.cls[i](x)), 1) for i, x in enumerate(feats)]  # (B, no, h, w)
        b = feats[0].shape[0]
        coefs = torch.cat(
            [self.mask[i](x).view(b, self.nm, -1) for i, x in enumerate(feats)], 2
        )  # (B, nm, N)
        if self.training:
            return raw, coefs, proto
        return self.decode(raw, coefs), proto

    def decode(self, raw: list[torch.Tensor], coefs: torch.Tensor) -> torch.Tensor:
        """Raw level maps + coefficients -> (B, N, 4 + nc + nm): xywh pixels, class sigmoid, coefficients."""
        b = raw[0].shape[0]
        shapes = [tuple(r.shape[2:]) for r in raw]
        points, stride = make_anchor_points(shapes, self.stride_values, raw[0].dtype, raw[0].device)
        flat = torch.cat([r.view(b, self.no, -1) for r in raw], 2).transpose(1, 2)  # (B, N, no)
        dist, cls = flat.split((4 * self.reg_max, self.nc), 2)
        xyxy = dist_to_xyxy(points, dfl_expectation(dist, self.reg_max)) * stride  # (B, N, 4) pixels
        xywh = torch.cat(((xyxy[..., :2] + xyxy[..., 2:]) / 2, xyxy[..., 2:] - xyxy[..., :2]), -1)
        return torch.cat((xywh, cls.sigmoid(), coefs.transpose(1, 2)), 2)
