"""GR-ConvNet (Kumra et al. 2020; REFERENCE.md "GR-ConvNet / GG-CNN"), the outside comparator of Table 3.

9x9 conv -> two stride-2 convs -> 5 residual blocks -> three transposed convs -> four 1x1 output convs:
grasp quality Q, cos 2 theta, sin 2 theta and width / 150, one value per input pixel (linear outputs, as the
original). About 1.9 M parameters at ``channels=32``. Sizes: (B, in_ch, H, W) -> 4 x (B, 1, H, W), H, W % 4 == 0.
"""

from __future__ import annotations

import torch
from torch import nn


def _cbr(c_in: int, c_out: int, k: int, s: int = 1, p: int = 0) -> nn.Sequential:
    return nn.Sequential(nn.Conv2d(c_in, c_out, k, s, p), nn.BatchNorm2d(c_out), nn.ReLU(inplace=True))


class ResidualBlock(nn.Module):
    def __init__(self, c: int):
        super().__init__()
        self.body = nn.Sequential(
            nn.Conv2d(c, c, 3, padding=1), nn.BatchNorm2d(c), nn.ReLU(inplace=True), nn.Conv2d(c, c, 3, padding=1),
            nn.BatchNorm2d(c),
        )  # fmt: skip

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return x + self.body(x)


class GRConvNet(nn.Module):
    def __init__(self, in_ch: int = 3, channels: int = 32, n_residual: int = 5, dropout: float = 0.1):
        super().__init__()
        c = int(channels)
        self.encoder = nn.Sequential(_cbr(in_ch, c, 9, 1, 4), _cbr(c, 2 * c, 4, 2, 1), _cbr(2 * c, 4 * c, 4, 2, 1))
        self.residual = nn.Sequential(*[ResidualBlock(4 * c) for _ in range(n_residual)])

        def up(c_in: int, c_out: int) -> nn.Sequential:
            return nn.Sequential(
                nn.ConvTranspose2d(c_in, c_out, 4, 2, 1), nn.BatchNorm2d(c_out), nn.ReLU(inplace=True)
            )

        self.decoder = nn.Sequential(
            up(4 * c, 2 * c), up(2 * c, c), nn.ConvTranspose2d(c, c, 9, 1, 4), nn.BatchNorm2d(c), nn.ReLU(inplace=True)
        )
        self.drop = nn.Dropout(dropout)
        self.q, self.cos, self.sin, self.width = (nn.Conv2d(c, 1, 1) for _ in range(4))

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
        y = self.drop(self.decoder(self.residual(self.encoder(x))))
        return self.q(y), self.cos(y), self.sin(y), self.width(y)
