"""Grasp-map losses: the paper's focal loss (IAFFGA-Net), AFFGA-Net's BCE, and GR-ConvNet's smooth-L1.

Focal loss, the paper's equation in "AFFGA-Net with the optimized loss function" (Lin et al. 2017):

    FL(p_t) = -alpha_t (1 - p_t)^gamma log(p_t),   p_t = p if y = 1 else 1 - p,  alpha_t = alpha if y = 1 else 1 - alpha

with alpha = 0.25, gamma = 2 (paper, Table 3 text). It is summed and normalised by the number of positives (as
RetinaNet): positive pixels for the confidence map, positive (pixel, bin) entries for the angle map. The angle
loss is computed on the labelled (confidence-band) pixels, where an angle is defined, and weighted x 10; the
width is a BCE on the positive pixels (REFERENCE.md "AFFGA-Net", Training: BCE(conf) + 10 BCE(angle) + BCE(width)).
``kind="bce"`` is AFFGA-Net's original loss: mean BCE on the confidence map, on the angle bins of the band pixels
and on the width.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from datasets.grasp_maps import SYMMETRIC_BASE, UNCONSTRAINED


def focal_loss(logits: torch.Tensor, target: torch.Tensor, alpha: float = 0.25, gamma: float = 2.0) -> torch.Tensor:
    """Element-wise FL(p_t) of the paper's equation (numerically stable from logits); same shape as the input."""
    ce = F.binary_cross_entropy_with_logits(logits, target, reduction="none")  # -log p_t
    p = torch.sigmoid(logits)
    p_t = p * target + (1 - p) * (1 - target)
    alpha_t = alpha * target + (1 - alpha) * (1 - target)
    return alpha_t * (1 - p_t).pow(gamma) * ce


def angle_targets(codes: torch.Tensor, n_bins: int) -> torch.Tensor:
    """Angle codes (N,) (``datasets.grasp_maps``) -> multi-hot (N, n_bins) float."""
    k = torch.arange(n_bins, device=codes.device)[None]
    c = codes.long()[:, None]
    sym = (c >= SYMMETRIC_BASE) & (c < UNCONSTRAINED)
    b = torch.where(sym, c - SYMMETRIC_BASE, c)
    hit = ((k == b) & (c >= 0) & (c < UNCONSTRAINED)) | (sym & (k == b + n_bins // 2)) | (c == UNCONSTRAINED)
    return hit.float()


def sample_at(maps: torch.Tensor, b: torch.Tensor, y: torch.Tensor, x: torch.Tensor, hw: tuple[int, int]) -> torch.Tensor:
    """Bilinear values (N, C) of low-resolution ``maps`` (B, C, h, w) at full-resolution pixels (b, y, x) of an
    (H, W) image: exactly ``F.interpolate(maps, (H, W), mode="bilinear", align_corners=False)[b, :, y, x]``."""
    H, W = hw
    B = maps.shape[0]
    counts = torch.bincount(b, minlength=B)
    n_max = int(counts.max()) if b.numel() else 0
    order = torch.argsort(b, stable=True)
    starts = torch.cumsum(counts, 0) - counts
    slot = torch.empty_like(b)
    slot[order] = torch.arange(b.numel(), device=b.device) - starts[b[order]]
    grid = torch.zeros(B, 1, max(n_max, 1), 2, device=maps.device)
    grid[b, 0, slot, 0] = (2 * x.float() + 1) / W - 1
    grid[b, 0, slot, 1] = (2 * y.float() + 1) / H - 1
    v = F.grid_sample(maps, grid, mode="bilinear", padding_mode="border", align_corners=False)  # (B, C, 1, n_max)
    return v[:, :, 0].permute(0, 2, 1)[b, slot]


class AGALoss(nn.Module):
    """Loss of AFFGA-Net outputs (``forward_logits``) against the AGA maps of ``datasets.grasp_maps``."""

    def __init__(self, kind: str = "focal", alpha: float = 0.25, gamma: float = 2.0, angle_weight: float = 10.0,
                 width_weight: float = 1.0):  # fmt: skip
        super().__init__()
        if kind not in ("focal", "bce"):
            from datasets.errors import ConfigError

            raise ConfigError(f"model.loss.kind={kind!r}: choose focal (IAFFGA-Net) or bce (AFFGA-Net)")
        self.kind, self.alpha, self.gamma = kind, float(alpha), float(gamma)
        self.angle_weight, self.width_weight = float(angle_weight), float(width_weight)

    def forward(self, conf_logit, angle_logit_s2, width_logit, batch: dict) -> tuple[torch.Tensor, dict]:
        conf_t = batch["confidence"].unsqueeze(1)  # (B, 1, H, W)
        hw = conf_t.shape[-2:]
        n_bins = angle_logit_s2.shape[1]
        pos = batch["confidence"] > 0.5
        b, y, x = pos.nonzero(as_tuple=True)
        n_pos = max(int(b.numel()), 1)
        if self.kind == "focal":
            l_conf = focal_loss(conf_logit, conf_t, self.alpha, self.gamma).sum() / n_pos
        else:
            l_conf = F.binary_cross_entropy_with_logits(conf_logit, conf_t)
        zero = conf_logit.sum() * 0
        if b.numel():
            a_logit = sample_at(angle_logit_s2, b, y, x, hw)  # (N, bins)
            a_t = angle_targets(batch["angle_code"][b, y, x], n_bins)
            if self.kind == "focal":
                l_angle = focal_loss(a_logit, a_t, self.alpha, self.gamma).sum() / a_t.sum().clamp_min(1)
            else:
                l_angle = F.binary_cross_entropy_with_logits(a_logit, a_t)
            l_width = F.binary_cross_entropy_with_logits(width_logit[b, 0, y, x], batch["width"][b, y, x])
        else:
            l_angle = l_width = zero
        total = l_conf + self.angle_weight * l_angle + self.width_weight * l_width
        return total, {"conf": l_conf.detach(), "angle": l_angle.detach(), "width": l_width.detach()}


class GRConvLoss(nn.Module):
    """GR-ConvNet: smooth-L1 on Q, cos 2 theta, sin 2 theta and width (mean over pixels, summed over maps)."""

    def forward(self, q, cos, sin, width, batch: dict) -> tuple[torch.Tensor, dict]:
        items = {
            name: F.smooth_l1_loss(pred[:, 0], batch[name])
            for name, pred in (("q", q), ("cos", cos), ("sin", sin), ("width", width))
        }
        return sum(items.values()), {k: v.detach() for k, v in items.items()}
