"""AFFGA-Net (Wang et al. 2021; REFERENCE.md "AFFGA-Net"), the network of the paper's IAFFGA-Net.

- Backbone: ``training.models.resnet.ResNetBackbone`` (output stride 16): low-level (stride 4) + deep (stride 16).
- HASP (hybrid atrous spatial pyramid) on the deep feature, every conv followed by BN + ReLU:
  small = concat(1x1 -> 512, 3x3 dilation 6 -> 256) -> 1x1 -> 256;  big = concat(3x3 d12 -> 512, 3x3 d18 -> 256)
  -> 1x1 -> 256;  all = concat of the four (1536) -> 1x1 -> 256. Each projection: BN, ReLU, Dropout 0.5.
- Adaptive decoder at stride 4: low-level -> 1x1 -> 48; confidence head on concat(conv3x3(small + low), big)
  (512 ch), angle and width heads on concat(all, low) (304 ch). Each head: two 3x3 conv-BN-ReLU-Dropout -> a
  stride-2 ConvTranspose -> 1x1 -> bilinear up to the input size.
- Outputs: confidence (1, sigmoid), angle (120 bins over [0, 2 pi), independent sigmoids), width (sigmoid, x 200 px).

``width`` scales all the paper's channel counts (1.0 = the paper). ``forward`` is the deployed form (probabilities
at input resolution); ``forward_logits`` is what the loss uses: confidence and width logits at input resolution and
the angle logits at stride 2, before the final bilinear x2 (the loss samples them bilinearly at the labelled
pixels, which equals upsampling all 120 channels first and then picking those pixels).
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import nn

from training.models.resnet import ResNetBackbone, conv_bn


def _c(n: int, width: float) -> int:
    return max(8, int(round(n * width)))


class HASP(nn.Module):
    """(B, C, h, w) -> small, big, all: each (B, 256 w, h, w)."""

    def __init__(self, c_in: int, width: float = 1.0, dropout: float = 0.5, rates: tuple[int, int, int] = (6, 12, 18)):
        super().__init__()
        c512, c256 = _c(512, width), _c(256, width)
        r6, r12, r18 = rates
        self.b1 = conv_bn(c_in, c512, 1)
        self.b6 = conv_bn(c_in, c256, 3, d=r6)
        self.b12 = conv_bn(c_in, c512, 3, d=r12)
        self.b18 = conv_bn(c_in, c256, 3, d=r18)

        def proj(c: int) -> nn.Sequential:
            return nn.Sequential(*conv_bn(c, c256, 1), nn.Dropout(dropout))

        self.small, self.big = proj(c512 + c256), proj(c512 + c256)
        self.all = proj(2 * (c512 + c256))
        self.out_channels = c256

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        y1, y6, y12, y18 = self.b1(x), self.b6(x), self.b12(x), self.b18(x)
        return (
            self.small(torch.cat([y1, y6], 1)),
            self.big(torch.cat([y12, y18], 1)),
            self.all(torch.cat([y1, y6, y12, y18], 1)),
        )


class Head(nn.Module):
    """(B, C, H/4, W/4) -> (B, out, H/2, W/2) logits: 2 x (3x3 conv-BN-ReLU-Dropout), ConvTranspose x2, 1x1."""

    def __init__(self, c_in: int, c_out: int, width: float = 1.0, dropout: tuple[float, float] = (0.5, 0.1)):
        super().__init__()
        c1, c2 = _c(256, width), _c(128, width)
        self.body = nn.Sequential(
            *conv_bn(c_in, c1, 3), nn.Dropout(dropout[0]), *conv_bn(c1, c2, 3), nn.Dropout(dropout[1]),
            nn.ConvTranspose2d(c2, c2, 4, stride=2, padding=1), nn.BatchNorm2d(c2), nn.ReLU(inplace=True),
            nn.Conv2d(c2, c_out, 1),
        )  # fmt: skip

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.body(x)


class AFFGANet(nn.Module):
    """(B, in_ch, H, W) -> confidence (B, 1, H, W), angle (B, angle_bins, H, W), width (B, 1, H, W) in [0, 1]."""

    def __init__(
        self, depth: int = 101, in_ch: int = 3, backbone_width: float = 1.0, width: float = 1.0,
        angle_bins: int = 120, hasp_dropout: float = 0.5, head_dropout: tuple[float, float] = (0.5, 0.1),
        hasp_rates: tuple[int, int, int] = (6, 12, 18),
    ):  # fmt: skip
        super().__init__()
        self.angle_bins = int(angle_bins)
        self.backbone = ResNetBackbone(depth, in_ch, backbone_width)
        self.hasp = HASP(self.backbone.deep_channels, width, hasp_dropout, tuple(hasp_rates))
        c256, c48 = self.hasp.out_channels, _c(48, width)
        self.low = conv_bn(self.backbone.low_channels, c48, 1)
        self.fuse_small = conv_bn(c256 + c48, c256, 3)
        hd = tuple(head_dropout)
        self.conf_head = Head(2 * c256, 1, width, hd)
        self.angle_head = Head(c256 + c48, self.angle_bins, width, hd)
        self.width_head = Head(c256 + c48, 1, width, hd)
        # prior-probability bias of the classifier outputs (Lin et al. 2017, the focal-loss paper): p = 0.01 at
        # the start, so the ~99% background pixels do not swamp the first updates
        for head in (self.conf_head, self.angle_head):
            nn.init.constant_(head.body[-1].bias, -math.log((1 - 0.01) / 0.01))

    def forward_logits(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """confidence logits (B,1,H,W), angle logits at stride 2 (B,bins,H/2,W/2), width logits (B,1,H,W)."""
        size = x.shape[-2:]
        low, deep = self.backbone(x)  # (B, cl, H/4, W/4), (B, cd, H/16, W/16)
        small, big, all_ = self.hasp(deep)
        s4 = low.shape[-2:]
        up = lambda t: F.interpolate(t, size=s4, mode="bilinear", align_corners=False)  # noqa: E731
        low48 = self.low(low)
        conf_in = torch.cat([self.fuse_small(torch.cat([up(small), low48], 1)), up(big)], 1)
        aw_in = torch.cat([up(all_), low48], 1)
        full = lambda t: F.interpolate(t, size=size, mode="bilinear", align_corners=False)  # noqa: E731
        return full(self.conf_head(conf_in)), self.angle_head(aw_in), full(self.width_head(aw_in))

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        conf, angle, width = self.forward_logits(x)
        angle = F.interpolate(angle, size=x.shape[-2:], mode="bilinear", align_corners=False)
        return torch.sigmoid(conf), torch.sigmoid(angle), torch.sigmoid(width)

    def forward_deploy(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """The exported form: confidence and width probabilities at input resolution, the angle *logits* at stride
        2. Bilinear upsampling is linear and the sigmoid is monotonic, so sampling these logits bilinearly at a
        peak and taking the best bin equals the argmax of ``forward``'s full-resolution angle map there, without
        computing 120 full-resolution channels (measured: ~20 ms of a ~65 ms onnxruntime run at 320x320)."""
        conf, angle, width = self.forward_logits(x)
        return torch.sigmoid(conf), angle, torch.sigmoid(width)
