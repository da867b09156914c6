"""YOLOv5-seg loss: CIoU box, objectness (BCE vs detached clamped IoU), class BCE, prototype-mask BCE.

Targets are rows ``[image_index, class, x, y, w, h]`` (xywh normalised to [0, 1]); ``masks`` holds one GT mask
per target row at prototype resolution (H/4, W/4), float in [0, 1].
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import nn


def bbox_ciou(box1: torch.Tensor, box2: torch.Tensor, eps: float = 1e-7) -> torch.Tensor:
    """Complete IoU of matching rows of two (n, 4) xywh tensors -> (n,)."""
    (x1, y1, w1, h1), (x2, y2, w2, h2) = box1.unbind(-1), box2.unbind(-1)
    b1x1, b1x2, b1y1, b1y2 = x1 - w1 / 2, x1 + w1 / 2, y1 - h1 / 2, y1 + h1 / 2
    b2x1, b2x2, b2y1, b2y2 = x2 - w2 / 2, x2 + w2 / 2, y2 - h2 / 2, y2 + h2 / 2
    inter = (torch.min(b1x2, b2x2) - torch.max(b1x1, b2x1)).clamp(0) * (
        torch.min(b1y2, b2y2) - torch.max(b1y1, b2y1)
    ).clamp(0)
    union = w1 * h1 + w2 * h2 - inter + eps
    iou = inter / union
    cw = torch.max(b1x2, b2x2) - torch.min(b1x1, b2x1)
    ch = torch.max(b1y2, b2y2) - torch.min(b1y1, b2y1)
    c2 = cw**2 + ch**2 + eps  # enclosing-box diagonal squared
    rho2 = (x2 - x1) ** 2 + (y2 - y1) ** 2  # centre distance squared
    v = (4 / math.pi**2) * (torch.atan(w2 / (h2 + eps)) - torch.atan(w1 / (h1 + eps))).pow(2)
    with torch.no_grad():
        alpha = v / (v - iou + (1 + eps))
    return iou - (rho2 / c2 + v * alpha)


def crop_mask(masks: torch.Tensor, boxes: torch.Tensor) -> torch.Tensor:
    """Zero (n, h, w) masks outside their (n, 4) xyxy boxes (given in mask pixels)."""
    _, h, w = masks.shape
    x1, y1, x2, y2 = boxes[:, :, None, None].unbind(1)
    cols = torch.arange(w, device=masks.device, dtype=masks.dtype)[None, None, :]
    rows = torch.arange(h, device=masks.device, dtype=masks.dtype)[None, :, None]
    return masks * ((cols >= x1) & (cols < x2) & (rows >= y1) & (rows < y2))


def xywh2xyxy(x: torch.Tensor) -> torch.Tensor:
    xy, wh = x[..., :2], x[..., 2:4] / 2
    return torch.cat((xy - wh, xy + wh), -1)


class YoloSegLoss(nn.Module):
    """YOLOv5-seg ``ComputeLoss`` with its target assignment.

    Gains (box 0.05, cls 0.5, obj 1.0) are pre-scaled as YOLOv5 does: x 3/nl, cls x nc/80, obj x (imgsz/640)^2.
    Returns (loss * batch_size, detached [box, seg, obj, cls]) like YOLOv5 (its lr is tuned for that scale).
    """

    def __init__(
        self,
        anchors: torch.Tensor,  # (nl, na, 2) pixels
        strides: torch.Tensor,  # (nl,)
        nc: int,
        nm: int = 32,
        imgsz: int = 640,
        box: float = 0.05,
        cls: float = 0.5,
        obj: float = 1.0,
        anchor_t: float = 4.0,
        balance=(4.0, 1.0, 0.4),
        label_smoothing: float = 0.0,
    ):
        super().__init__()
        nl = anchors.shape[0]
        self.nl, self.na, self.nc, self.nm = nl, anchors.shape[1], nc, nm
        self.register_buffer("anchors_grid", anchors / strides.view(-1, 1, 1))  # anchors in grid units
        self.box_gain = box * 3 / nl
        self.cls_gain = cls * nc / 80 * 3 / nl
        self.obj_gain = obj * (imgsz / 640) ** 2 * 3 / nl
        self.anchor_t = anchor_t
        self.balance = list(balance)
        self.cp, self.cn = 1.0 - 0.5 * label_smoothing, 0.5 * label_smoothing

    def forward(
        self, preds: list[torch.Tensor], proto: torch.Tensor, targets: torch.Tensor, masks: torch.Tensor
    ):
        dev = proto.device
        bs, _, mh, mw = proto.shape
        lbox, lobj, lcls, lseg = (torch.zeros((), device=dev) for _ in range(4))
        tcls, tbox, indices, anch, tidx, xywhn = self.build_targets(preds, targets)
        for i, pi in enumerate(preds):
            b, a, gj, gi = indices[i]
            tobj = torch.zeros(pi.shape[:4], dtype=pi.dtype, device=dev)
            n = b.shape[0]
            if n:
                pxy, pwh, _, pcls, pmask = pi[b, a, gj, gi].split((2, 2, 1, self.nc, self.nm), 1)
                pbox = torch.cat((pxy.sigmoid() * 2 - 0.5, (pwh.sigmoid() * 2) ** 2 * anch[i]), 1)
                iou = bbox_ciou(pbox, tbox[i])
                lbox = lbox + (1.0 - iou).mean()
                tobj[b, a, gj, gi] = iou.detach().clamp(0).to(tobj.dtype)
                if self.nc > 1:
                    t = torch.full_like(pcls, self.cn)
                    t[torch.arange(n, device=dev), tcls[i]] = self.cp
                    lcls = lcls + F.binary_cross_entropy_with_logits(pcls, t)
                marea = xywhn[i][:, 2:].prod(1)  # normalised box area
                mxyxy = xywh2xyxy(xywhn[i] * torch.tensor([mw, mh, mw, mh], device=dev))
                for bi in b.unique():
                    j = b == bi
                    lseg = lseg + self.single_mask_loss(
                        masks[tidx[i][j]], pmask[j], proto[bi], mxyxy[j], marea[j]
                    )
            lobj = lobj + F.binary_cross_entropy_with_logits(pi[..., 4], tobj) * self.balance[i]
        lbox = lbox * self.box_gain
        lobj = lobj * self.obj_gain
        lcls = lcls * self.cls_gain
        lseg = lseg * self.box_gain / bs
        loss = lbox + lobj + lcls + lseg
        return loss * bs, torch.stack((lbox, lseg, lobj, lcls)).detach()

    @staticmethod
    def single_mask_loss(gt, pred, proto, xyxy, area):
        """BCE of coef @ proto vs the GT mask, cropped to the GT box, mean over pixels, / normalised box area."""
        nm, h, w = proto.shape
        pred_mask = (pred @ proto.view(nm, -1)).view(-1, h, w)  # (n, h, w) logits
        loss = F.binary_cross_entropy_with_logits(pred_mask, gt, reduction="none")
        return (crop_mask(loss, xyxy).mean(dim=(1, 2)) / area.clamp_min(1e-9)).mean()

    def build_targets(self, preds, targets):
        """YOLOv5 assignment: anchor ratio max(r, 1/r) < anchor_t, own cell plus the 2 nearest neighbours."""
        na, nt, dev = self.na, targets.shape[0], targets.device
        tcls, tbox, indices, anch, tidxs, xywhn = [], [], [], [], [], []
        gain = torch.ones(8, device=dev)
        ai = torch.arange(na, device=dev).float().view(na, 1).repeat(1, nt)
        ti = torch.arange(nt, device=dev).float().view(1, nt).repeat(na, 1)
        targets = torch.cat((targets.repeat(na, 1, 1), ai[..., None], ti[..., None]), 2)  # (na, nt, 8)
        g = 0.5
        off = torch.tensor([[0, 0], [1, 0], [0, 1], [-1, 0], [0, -1]], device=dev).float() * g
        for i in range(self.nl):
            anchors, shape = self.anchors_grid[i], preds[i].shape
            gain[2:6] = torch.tensor(shape, device=dev)[[3, 2, 3, 2]].float()
            t = targets * gain  # xywh in grid units
            if nt:
                r = t[..., 4:6] / anchors[:, None]
                t = t[torch.max(r, 1 / r).max(2)[0] < self.anchor_t]
                gxy = t[:, 2:4]
                gxi = gain[[2, 3]] - gxy
                j, k = ((gxy % 1 < g) & (gxy > 1)).T
                l, m = ((gxi % 1 < g) & (gxi > 1)).T
                j = torch.stack((torch.ones_like(j), j, k, l, m))
                t = t.repeat((5, 1, 1))[j]
                offsets = (torch.zeros_like(gxy)[None] + off[:, None])[j]
            else:
                t = targets[0]
                offsets = torch.zeros_like(t[:, 2:4])
            bc, gxy, gwh, at = t.split((2, 2, 2, 2), 1)
            (a, tidx), (b, c) = at.long().T, bc.long().T
            gij = (gxy - offsets).long()
            gi = gij[:, 0].clamp(0, shape[3] - 1)
            gj = gij[:, 1].clamp(0, shape[2] - 1)
            indices.append((b, a, gj, gi))
            tbox.append(torch.cat((gxy - torch.stack((gi, gj), 1), gwh), 1))
            anch.append(anchors[a])
            tcls.append(c)
            tidxs.append(tidx)
            xywhn.append(torch.cat((gxy, gwh), 1) / gain[2:6])
        return tcls, tbox, indices, anch, tidxs, xywhn
