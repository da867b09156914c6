"""YOLO-EASB: YOLOv5-seg with E-A-SPPFCSPC and the BiFPNC neck (paper section "YOLO-EASB instance segmentation").

One class, ``YoloSeg``, covers the whole ablation: ``spp`` in {sppf, sppfcspc, e_a_sppfcspc} and
``neck`` in {fpn_pan, bifpnc}. ``spp=sppf, neck=fpn_pan`` is the YOLOv5-seg baseline; ``e_a_sppfcspc`` +
``bifpnc`` is YOLO-EASB. Scales follow YOLOv5 (n: depth 0.33 width 0.25, s: 0.33 / 0.50).
``head`` picks the detection head on top of either: ``anchor`` (YOLOv5-seg's, the paper's) or ``anchor_free``
(``training.models.yolo_head_af.DecoupledSegmentHead``, the YOLOv8-seg design).

Anchor head, training mode: ([P3, P4, P5] raw maps (B, 3, H_l, W_l, 5+nc+nm), proto (B, nm, H/4, W/4)).
Anchor head, eval/export:   (pred (B, N, 5+nc+nm) decoded as YOLOv5-seg export does, proto (B, nm, H/4, W/4)).
Anchor-free head: see its module (training: raw maps, coefficients, proto; eval: pred (B, N, 4+nc+nm), proto).
Input: RGB float in [0, 1], NCHW, H and W multiples of 32.
"""

from __future__ import annotations

import math

import torch
from torch import nn

from training.models.yolo_blocks import C3, SPPF, SPPFCSPC, BiFPNCFusion, Conv, Proto
from training.models.yolo_head_af import DecoupledSegmentHead

ANCHORS = ((10, 13, 16, 30, 33, 23), (30, 61, 62, 45, 59, 119), (116, 90, 156, 198, 373, 326))
SCALES = {"n": (0.33, 0.25), "s": (0.33, 0.50), "m": (0.67, 0.75), "l": (1.0, 1.0)}
SPP_CHOICES = ("sppf", "sppfcspc", "e_a_sppfcspc")
NECK_CHOICES = ("fpn_pan", "bifpnc")
HEAD_CHOICES = ("anchor", "anchor_free")


def _width(c: int, width: float) -> int:
    return int(math.ceil(c * width / 8) * 8)


def _depth(n: int, depth: float) -> int:
    return max(round(n * depth), 1)


class Backbone(nn.Module):
    """CSP-Darknet: returns (P3 /8, P4 /16, P5 /32 after the SPP block)."""

    def __init__(self, depth: float, width: float, spp: str, eca_gamma: float, eca_b: float):
        super().__init__()
        c = [_width(x, width) for x in (64, 128, 256, 512, 1024)]
        self.stem = Conv(3, c[0], 6, 2, 2)  # /2
        self.stage2 = nn.Sequential(Conv(c[0], c[1], 3, 2), C3(c[1], c[1], _depth(3, depth)))  # /4
        self.stage3 = nn.Sequential(Conv(c[1], c[2], 3, 2), C3(c[2], c[2], _depth(6, depth)))  # /8 -> P3
        self.stage4 = nn.Sequential(Conv(c[2], c[3], 3, 2), C3(c[3], c[3], _depth(9, depth)))  # /16 -> P4
        self.stage5 = nn.Sequential(Conv(c[3], c[4], 3, 2), C3(c[4], c[4], _depth(3, depth)))  # /32
        if spp == "sppf":
            self.spp = SPPF(c[4], c[4], 5)
        else:
            self.spp = SPPFCSPC(c[4], c[4], 5, attention=spp == "e_a_sppfcspc", gamma=eca_gamma, b=eca_b)
        self.out_channels = (c[2], c[3], c[4])

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        p3 = self.stage3(self.stage2(self.stem(x)))
        p4 = self.stage4(p3)
        return p3, p4, self.spp(self.stage5(p4))


class Neck(nn.Module):
    """YOLOv5's FPN + PAN, with every concat optionally replaced by a BiFPNC fusion node (Eq. 3-7).

    BiFPNC nodes take the backbone feature of their level as the shallow skip x0: the top-down nodes fuse
    (backbone P_l, upsampled deeper feature), the bottom-up nodes fuse (backbone P_l, lateral feature,
    downsampled shallower output) -- three inputs as in Eq. (4).
    """

    def __init__(self, channels: tuple[int, int, int], depth: float, neck: str, eps: float):
        super().__init__()
        c3, c4, c5 = channels
        n = _depth(3, depth)
        self.bifpn = neck == "bifpnc"
        self.lat5 = Conv(c5, c4, 1)  # h5 (c4 ch, /32)
        self.up = nn.Upsample(scale_factor=2, mode="nearest")
        self.td4 = C3(2 * c4, c4, n, shortcut=False)
        self.lat4 = Conv(c4, c3, 1)  # h4 (c3 ch, /16)
        self.td3 = C3(2 * c3, c3, n, shortcut=False)  # out P3
        self.down3 = Conv(c3, c3, 3, 2)
        self.bu4 = C3(2 * c3, c4, n, shortcut=False)  # out P4
        self.down4 = Conv(c4, c4, 3, 2)
        self.bu5 = C3(2 * c4, c5, n, shortcut=False)  # out P5
        if self.bifpn:
            self.fuse_td4 = BiFPNCFusion([c4, c4], c4, eps)
            self.fuse_td3 = BiFPNCFusion([c3, c3], c3, eps)
            self.fuse_bu4 = BiFPNCFusion([c4, c3, c3], c3, eps)
            self.fuse_bu5 = BiFPNCFusion([c5, c4, c4], c4, eps)
        self.out_channels = (c3, c4, c5)

    def forward(self, p3, p4, p5):
        h5 = self.lat5(p5)
        x = self.fuse_td4([p4, self.up(h5)]) if self.bifpn else torch.cat((self.up(h5), p4), 1)
        h4 = self.lat4(self.td4(x))
        x = self.fuse_td3([p3, self.up(h4)]) if self.bifpn else torch.cat((self.up(h4), p3), 1)
        o3 = self.td3(x)
        x = self.fuse_bu4([p4, h4, self.down3(o3)]) if self.bifpn else torch.cat((self.down3(o3), h4), 1)
        o4 = self.bu4(x)
        x = self.fuse_bu5([p5, h5, self.down4(o4)]) if self.bifpn else torch.cat((self.down4(o4), h5), 1)
        return o3, o4, self.bu5(x)


class SegmentHead(nn.Module):
    """Per level a 1x1 conv to na*(5+nc+nm); Proto on P3; YOLOv5 decode in eval mode."""

    def __init__(self, nc: int, channels: tuple[int, int, int], npr: int, nm: int, anchors, strides):
        super().__init__()
        self.nc, self.nm, self.no = nc, nm, 5 + nc + nm
        self.nl, self.na = len(channels), len(anchors[0]) // 2
        self.register_buffer("strides", torch.tensor(strides, dtype=torch.float32))
        self.register_buffer("anchors", torch.tensor(anchors, dtype=torch.float32).view(self.nl, self.na, 2))
        self.m = nn.ModuleList(nn.Conv2d(c, self.na * self.no, 1) for c in channels)
        self.proto = Proto(channels[0], npr, nm)

    def init_biases(self, imgsz: int = 640) -> None:
        """YOLOv5 prior: obj += log(8 / (640/s)^2), cls += log(0.6 / (nc - 0.99999))."""
        for conv, s in zip(self.m, self.strides.tolist()):
            b = conv.bias.view(self.na, -1)
            with torch.no_grad():
                b[:, 4] += math.log(8 / (imgsz / s) ** 2)
                b[:, 5 : 5 + self.nc] += math.log(0.6 / (self.nc - 0.99999))

    def forward(self, feats):
        proto = self.proto(feats[0])  # (B, nm, H/4, W/4)
        raw = []
        for i, x in enumerate(feats):
            b, _, h, w = x.shape
            raw.append(self.m[i](x).view(b, self.na, self.no, h, w).permute(0, 1, 3, 4, 2).contiguous())
        if self.training:
            return raw, proto
        return torch.cat([self.decode(i, r) for i, r in enumerate(raw)], 1), proto

    def decode(self, i: int, r: torch.Tensor) -> torch.Tensor:
        """(B, na, h, w, no) raw -> (B, na*h*w, no): xywh pixels, obj/cls sigmoid, mask coefficients raw."""
        b, _, h, w, _ = r.shape
        ys, xs = torch.meshgrid(torch.arange(h, dtype=r.dtype), torch.arange(w, dtype=r.dtype), indexing="ij")
        grid = torch.stack((xs, ys), -1).view(1, 1, h, w, 2) - 0.5  # (1, 1, h, w, 2)
        anchor = self.anchors[i].view(1, self.na, 1, 1, 2)
        xy, wh, conf, mask = r.split((2, 2, self.nc + 1, self.nm), 4)
        xy = (xy.sigmoid() * 2 + grid) * self.strides[i]
        wh = (wh.sigmoid() * 2) ** 2 * anchor
        return torch.cat((xy, wh, conf.sigmoid(), mask), 4).view(b, -1, self.no)


class YoloSeg(nn.Module):
    """YOLOv5-seg / YOLO-EASB instance segmentation network built from config values."""

    def __init__(
        self,
        nc: int = 10,
        scale: str = "n",
        depth_multiple: float | None = None,
        width_multiple: float | None = None,
        spp: str = "e_a_sppfcspc",
        neck: str = "bifpnc",
        nm: int = 32,
        eca_gamma: float = 1.5,
        eca_b: float = 1.0,
        bifpn_eps: float = 1e-4,
        anchors=ANCHORS,
        strides=(8, 16, 32),
        bias_init_imgsz: int = 640,
        head: str = "anchor",
        reg_max: int = 16,
    ):
        super().__init__()
        if head not in HEAD_CHOICES:
            raise ValueError(f"model.net.head={head!r}: choose one of {', '.join(HEAD_CHOICES)}")
        if spp not in SPP_CHOICES:
            raise ValueError(f"model.net.spp={spp!r}: choose one of {', '.join(SPP_CHOICES)}")
        if neck not in NECK_CHOICES:
            raise ValueError(f"model.net.neck={neck!r}: choose one of {', '.join(NECK_CHOICES)}")
        if scale not in SCALES and (depth_multiple is None or width_multiple is None):
            raise ValueError(
                f"model.net.scale={scale!r}: choose one of {', '.join(SCALES)} or set both multiples"
            )
        depth, width = SCALES.get(scale, (None, None))
        depth = depth_multiple if depth_multiple is not None else depth
        width = width_multiple if width_multiple is not None else width
        self.nc, self.nm, self.head_kind = nc, nm, head
        self.backbone = Backbone(depth, width, spp, eca_gamma, eca_b)
        self.neck = Neck(self.backbone.out_channels, depth, neck, bifpn_eps)
        npr = _width(256, width)
        if head == "anchor":
            self.head = SegmentHead(nc, self.neck.out_channels, npr, nm, anchors, strides)
        else:
            self.head = DecoupledSegmentHead(nc, self.neck.out_channels, npr, nm, strides, reg_max)
        self.head.init_biases(bias_init_imgsz)

    @property
    def objectness(self) -> bool:
        """Whether ``pred`` carries an objectness column (anchor head: 5+nc+nm; anchor-free: 4+nc+nm)."""
        return self.head_kind == "anchor"

    @property
    def anchors(self) -> torch.Tensor:
        """(nl, na, 2) anchor sizes in input pixels; (nl, 0, 2) for the anchor-free head."""
        if self.head_kind == "anchor":
            return self.head.anchors
        return torch.zeros(len(self.head.strides), 0, 2)

    @property
    def strides(self) -> torch.Tensor:
        return self.head.strides

    def forward(self, x: torch.Tensor):
        return self.head(self.neck(*self.backbone(x)))
