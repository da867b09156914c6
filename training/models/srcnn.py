"""Super-resolution networks of the paper's section "Image super-segmentation preprocessing based on improved SRCNN".

Two small architectures, both mapping a low-resolution image (N, c, H, W) in [0, 1] to (N, c, kH, kW):

* ``ImprovedSRCNN`` -- the paper's improved SRCNN (Fig. 3b; the FSRCNN design): no bicubic pre-upsampling, the
  network works at LR and a 9x9 deconvolution with stride k upsamples at the end.
* ``OriginalSRCNN`` -- the baseline of Fig. 3a: bicubic upsampling, then 9-1-5 convolutions with 64/32 filters,
  all at HR (which is why it is slower).

c is 1 (the Y channel, as in the paper) or 3 (RGB).
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn


def conv_prelu(c_in: int, c_out: int, kernel: int) -> nn.Sequential:
    """Conv k x k ("same" padding) followed by a per-channel PReLU."""
    return nn.Sequential(nn.Conv2d(c_in, c_out, kernel, padding=kernel // 2), nn.PReLU(c_out))


class ImprovedSRCNN(nn.Module):
    """Improved SRCNN: feature extraction -> shrinking -> m x mapping -> expanding -> deconvolution.

    Paper defaults d = 56, s = 12, m = 4, k = 2 (section "b. Improved SRCNN algorithm").
    """

    def __init__(self, channels: int = 1, d: int = 56, s: int = 12, m: int = 4, scale: int = 2):
        super().__init__()
        self.scale = scale
        self.feature = conv_prelu(channels, d, 5)  # (N, c, H, W) -> (N, d, H, W): 5x5 instead of SRCNN's 9x9
        self.shrink = conv_prelu(d, s, 1)  # (N, d, H, W) -> (N, s, H, W)
        self.mapping = nn.Sequential(*[conv_prelu(s, s, 3) for _ in range(m)])  # (N, s, H, W), m layers
        self.expand = conv_prelu(s, d, 1)  # (N, s, H, W) -> (N, d, H, W)
        # (N, d, H, W) -> (N, c, kH, kW): out = (H-1)k - 2*4 + 9 + (k-1) = kH
        self.deconv = nn.ConvTranspose2d(d, channels, 9, stride=scale, padding=4, output_padding=scale - 1)
        self._init_weights()

    def _init_weights(self) -> None:
        for mod in self.modules():
            if isinstance(mod, nn.Conv2d):
                nn.init.kaiming_normal_(mod.weight, a=0.25, nonlinearity="leaky_relu")
                nn.init.zeros_(mod.bias)
        nn.init.normal_(self.deconv.weight, std=1e-3)  # FSRCNN's choice: the deconv starts near zero
        nn.init.zeros_(self.deconv.bias)

    def forward(self, lr: torch.Tensor) -> torch.Tensor:
        x = self.feature(lr)
        x = self.shrink(x)
        x = self.mapping(x)
        x = self.expand(x)
        return self.deconv(x)  # (N, c, kH, kW)


class OriginalSRCNN(nn.Module):
    """Original SRCNN (Dong et al.): bicubic x k, then patch extraction 9x9/n1, non-linear mapping 1x1/n2,
    reconstruction 5x5/c. Defaults n1 = 64, n2 = 32 (the 9-1-5 network of Fig. 3a)."""

    def __init__(self, channels: int = 1, n1: int = 64, n2: int = 32, scale: int = 2):
        super().__init__()
        self.scale = scale
        self.extract = nn.Conv2d(channels, n1, 9, padding=4)  # (N, c, kH, kW) -> (N, n1, kH, kW)
        self.map = nn.Conv2d(n1, n2, 1)  # (N, n1, kH, kW) -> (N, n2, kH, kW)
        self.reconstruct = nn.Conv2d(n2, channels, 5, padding=2)  # (N, n2, kH, kW) -> (N, c, kH, kW)

    def forward(self, lr: torch.Tensor) -> torch.Tensor:
        x = F.interpolate(lr, scale_factor=self.scale, mode="bicubic", align_corners=False)  # (N, c, kH, kW)
        x = F.relu(self.extract(x))
        x = F.relu(self.map(x))
        return self.reconstruct(x)
