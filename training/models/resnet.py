"""ResNet 18/34/50/101 (He et al. 2016) as a DeepLabv3+-style backbone for AFFGA-Net (REFERENCE.md "AFFGA-Net").

Output stride 16: the stem (7x7 s2 + 3x3 max-pool s2), layer1 (stride 4), layer2 (8), layer3 (16) and a last stage
that keeps stride 16 and dilates its 3x3 convolutions by 2 instead. ``forward`` returns the stride-4 low-level
feature (layer1) and the stride-16 deep feature (layer4). For a 320x320 input and ResNet-101 at width 1 these are
(256, 80, 80) and (2048, 20, 20). ``width`` scales every channel count (a lighter CPU default).
"""

from __future__ import annotations

import torch
from torch import nn

DEPTHS = {18: ("basic", (2, 2, 2, 2)), 34: ("basic", (3, 4, 6, 3)), 50: ("bottleneck", (3, 4, 6, 3)),
          101: ("bottleneck", (3, 4, 23, 3))}  # fmt: skip


def conv_bn(c_in: int, c_out: int, k: int = 3, s: int = 1, d: int = 1, relu: bool = True) -> nn.Sequential:
    layers = [nn.Conv2d(c_in, c_out, k, s, padding=d * (k // 2), dilation=d, bias=False), nn.BatchNorm2d(c_out)]
    if relu:
        layers.append(nn.ReLU(inplace=True))
    return nn.Sequential(*layers)


class BasicBlock(nn.Module):
    expansion = 1

    def __init__(self, c_in: int, planes: int, stride: int = 1, dilation: int = 1):
        super().__init__()
        c_out = planes * self.expansion
        self.body = nn.Sequential(conv_bn(c_in, planes, 3, stride, dilation), conv_bn(planes, c_out, 3, 1, dilation, False))
        self.short = None if stride == 1 and c_in == c_out else conv_bn(c_in, c_out, 1, stride, relu=False)
        self.act = nn.ReLU(inplace=True)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.act(self.body(x) + (x if self.short is None else self.short(x)))


class Bottleneck(nn.Module):
    expansion = 4

    def __init__(self, c_in: int, planes: int, stride: int = 1, dilation: int = 1):
        super().__init__()
        c_out = planes * self.expansion
        self.body = nn.Sequential(
            conv_bn(c_in, planes, 1), conv_bn(planes, planes, 3, stride, dilation), conv_bn(planes, c_out, 1, relu=False)
        )
        self.short = None if stride == 1 and c_in == c_out else conv_bn(c_in, c_out, 1, stride, relu=False)
        self.act = nn.ReLU(inplace=True)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.act(self.body(x) + (x if self.short is None else self.short(x)))


class ResNetBackbone(nn.Module):
    """(B, in_ch, H, W) -> low (B, low_channels, H/4, W/4), deep (B, deep_channels, H/16, W/16)."""

    def __init__(self, depth: int = 101, in_ch: int = 3, width: float = 1.0):
        super().__init__()
        if depth not in DEPTHS:
            from datasets.errors import ConfigError

            raise ConfigError(f"model.net.depth={depth}: choose one of {sorted(DEPTHS)}")
        kind, counts = DEPTHS[depth]
        block = BasicBlock if kind == "basic" else Bottleneck
        planes = [max(8, int(round(p * width))) for p in (64, 128, 256, 512)]
        stem = max(8, int(round(64 * width)))
        self.stem = nn.Sequential(conv_bn(in_ch, stem, 7, 2), nn.MaxPool2d(3, 2, 1))  # stride 4
        c = stem
        stages = []
        # (stride, dilation) per stage: output stride 16, last stage dilated (DeepLabv3+)
        for i, (p, n, (s, d)) in enumerate(zip(planes, counts, ((1, 1), (2, 1), (2, 1), (1, 2)))):
            blocks = []
            for j in range(n):
                blocks.append(block(c, p, s if j == 0 else 1, d))
                c = p * block.expansion
            stages.append(nn.Sequential(*blocks))
            if i == 0:
                self.low_channels = c
        self.layer1, self.layer2, self.layer3, self.layer4 = stages
        self.deep_channels = c

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        low = self.layer1(self.stem(x))
        return low, self.layer4(self.layer3(self.layer2(low)))
