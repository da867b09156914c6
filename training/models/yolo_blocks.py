"""Building blocks of YOLOv5-seg and of the paper's YOLO-EASB additions.

YOLOv5 blocks (Conv, Bottleneck, C3, SPPF, Proto) follow the public YOLOv5 design as summarised in
REFERENCE.md. The paper's own contributions are hand-written here:

- ``eca_kernel_size`` / ``ECA``: paper Eq. (1)-(2), gamma = 1.5, b = 1.
- ``ADaFF``: the paper's adaptive dual attention feature fusion (section "E-A-SPPFCSPC").
- ``SPPFCSPC``: the CSP form of SPPF (YOLOv7 lineage), optionally carrying ECA + ADaFF (= E-A-SPPFCSPC).
- ``BiFPNCFusion``: one BiFPNC fusion node, paper Eq. (3)-(7), eps = 1e-4.
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import nn


class Conv(nn.Module):
    """Conv2d (no bias, 'same' padding) + BatchNorm (eps 1e-3, momentum 0.03) + SiLU."""

    def __init__(self, c1: int, c2: int, k: int = 1, s: int = 1, p: int | None = None):
        super().__init__()
        self.conv = nn.Conv2d(c1, c2, k, s, k // 2 if p is None else p, bias=False)
        self.bn = nn.BatchNorm2d(c2, eps=1e-3, momentum=0.03)
        self.act = nn.SiLU()

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.act(self.bn(self.conv(x)))


class Bottleneck(nn.Module):
    """1x1 -> 3x3, with a residual when ``shortcut`` and c1 == c2."""

    def __init__(self, c1: int, c2: int, shortcut: bool = True):
        super().__init__()
        self.cv1 = Conv(c1, c2, 1)
        self.cv2 = Conv(c2, c2, 3)
        self.add = shortcut and c1 == c2

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        y = self.cv2(self.cv1(x))
        return x + y if self.add else y


class C3(nn.Module):
    """CSP bottleneck with 3 convs: cv3(cat(m(cv1(x)), cv2(x))), hidden width c2/2."""

    def __init__(self, c1: int, c2: int, n: int = 1, shortcut: bool = True):
        super().__init__()
        c_ = c2 // 2
        self.cv1 = Conv(c1, c_, 1)
        self.cv2 = Conv(c1, c_, 1)
        self.cv3 = Conv(2 * c_, c2, 1)
        self.m = nn.Sequential(*(Bottleneck(c_, c_, shortcut) for _ in range(n)))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.cv3(torch.cat((self.m(self.cv1(x)), self.cv2(x)), 1))


class SPPF(nn.Module):
    """YOLOv5's fast spatial pyramid pooling: 1x1 to c1/2, three chained MaxPool5, concat of 4, 1x1."""

    def __init__(self, c1: int, c2: int, k: int = 5):
        super().__init__()
        c_ = c1 // 2
        self.cv1 = Conv(c1, c_, 1)
        self.cv2 = Conv(4 * c_, c2, 1)
        self.m = nn.MaxPool2d(k, 1, k // 2)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        x = self.cv1(x)
        y1 = self.m(x)
        y2 = self.m(y1)
        return self.cv2(torch.cat((x, y1, y2, self.m(y2)), 1))


def eca_kernel_size(channels: int, gamma: float = 1.5, b: float = 1.0) -> int:
    """Paper Eq. (1): k = |log2(C)/gamma + b/gamma|_odd, the odd integer nearest to t.

    Nearest odd to t is 2*round((t-1)/2)+1; an exact tie (t even, e.g. C=256 with gamma 1.5, b 1 gives
    t = 6.0) goes up, which is what the ECA reference rule (t -> t, or t+1 if even) gives as well.
    """
    t = abs((math.log2(channels) + b) / gamma)
    return 2 * math.floor(t / 2) + 1


class ECA(nn.Module):
    """Efficient channel attention, paper Eq. (1)-(2): GAP -> Conv1d(k) across channels -> sigmoid -> x * w."""

    def __init__(self, channels: int, gamma: float = 1.5, b: float = 1.0):
        super().__init__()
        self.k = eca_kernel_size(channels, gamma, b)
        self.conv = nn.Conv1d(1, 1, self.k, padding=(self.k - 1) // 2, bias=False)

    def weights(self, x: torch.Tensor) -> torch.Tensor:
        y = x.mean((2, 3)).unsqueeze(1)  # (B, 1, C): the global descriptor
        return torch.sigmoid(self.conv(y)).transpose(1, 2).unsqueeze(-1)  # (B, C, 1, 1): omega_i of Eq. (2)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return x * self.weights(x)


class GlobalContext(nn.Module):
    """GCNet-style global context: softmax attention pooling over all positions -> bottleneck transform."""

    def __init__(self, channels: int, reduction: int = 4):
        super().__init__()
        hidden = max(channels // reduction, 8)
        self.attn = nn.Conv2d(channels, 1, 1)
        self.transform = nn.Sequential(
            nn.Conv2d(channels, hidden, 1),
            nn.LayerNorm([hidden, 1, 1]),
            nn.ReLU(inplace=True),
            nn.Conv2d(hidden, channels, 1),
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        b, c, h, w = x.shape
        attn = self.attn(x).view(b, 1, h * w).softmax(-1)  # (B, 1, HW)
        context = torch.bmm(x.view(b, c, h * w), attn.transpose(1, 2)).view(b, c, 1, 1)  # (B, C, 1, 1)
        return x + self.transform(context)


class ADaFF(nn.Module):
    """Adaptive dual attention feature fusion (the paper's ADaFF, section "E-A-SPPFCSPC").

    What the paper states, and how it maps here:
      1. input and residual features are summed channel-wise:          s = x + r
      2. local attention is ECA:                                        l = ECA(s)
      3. global attention captures global context:                      g = GlobalContext(s)
      4. the two interact through a fusion strategy (adaptive):         m = sigmoid(l + g)
      5. local and global outputs are weighted and combined:            out = a_l * m*l + a_g * (1-m)*g

    Choices where the paper is silent, and why:
      - global branch = GCNet context block (attention pooling + 1x1 bottleneck with LayerNorm), because it is
        the standard cheap module that "captures global contextual information" for every position while ECA
        only models neighbouring-channel dependencies;
      - interaction = an AFF-style sigmoid gate over the sum of both branches, so each position/channel picks
        its mix of local and global evidence ("adaptive integration");
      - the adaptive learned weights (a_l, a_g) are normalised exactly like the BiFPN weights of Eq. (3)
        (ReLU, divide by sum + eps), initialised to 1 each, so they stay non-negative and sum to ~1.
    """

    def __init__(self, channels: int, gamma: float = 1.5, b: float = 1.0, eps: float = 1e-4):
        super().__init__()
        self.local = ECA(channels, gamma, b)
        self.glob = GlobalContext(channels)
        self.w = nn.Parameter(torch.ones(2))
        self.eps = eps

    def fusion_weights(self) -> torch.Tensor:
        w = F.relu(self.w)
        return w / (w.sum() + self.eps)

    def forward(self, x: torch.Tensor, residual: torch.Tensor) -> torch.Tensor:
        s = x + residual
        l, g = self.local(s), self.glob(s)
        m = torch.sigmoid(l + g)
        a = self.fusion_weights()
        return a[0] * m * l + a[1] * (1 - m) * g


class SPPFCSPC(nn.Module):
    """SPPF in CSP form (YOLOv7 lineage), hidden width c_ = c2.

    Branch A: 1x1 -> 3x3 -> 1x1 = x1, then three chained MaxPool5; cat[x1..x4] -> 1x1 -> 3x3.
    Branch B: 1x1 on the input.
    Plain SPPFCSPC: out = 1x1(cat(A, B)).
    With ``attention`` (E-A-SPPFCSPC): A is re-weighted by ECA (Eq. 1-2) and A, B are fused by ADaFF
    (B is the "input" feature, A the "residual" multiscale feature), then out = 1x1(ADaFF(B, ECA(A))).
    """

    def __init__(
        self, c1: int, c2: int, k: int = 5, attention: bool = False, gamma: float = 1.5, b: float = 1.0
    ):
        super().__init__()
        c_ = c2
        self.cv1 = Conv(c1, c_, 1)
        self.cv2 = Conv(c1, c_, 1)
        self.cv3 = Conv(c_, c_, 3)
        self.cv4 = Conv(c_, c_, 1)
        self.m = nn.MaxPool2d(k, 1, k // 2)
        self.cv5 = Conv(4 * c_, c_, 1)
        self.cv6 = Conv(c_, c_, 3)
        self.attention = attention
        if attention:
            self.eca = ECA(c_, gamma, b)
            self.adaff = ADaFF(c_, gamma, b)
            self.cv7 = Conv(c_, c2, 1)
        else:
            self.cv7 = Conv(2 * c_, c2, 1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        x1 = self.cv4(self.cv3(self.cv1(x)))
        x2 = self.m(x1)
        x3 = self.m(x2)
        a = self.cv6(self.cv5(torch.cat((x1, x2, x3, self.m(x3)), 1)))  # multiscale branch (B, c_, H, W)
        b = self.cv2(x)  # shortcut branch (B, c_, H, W)
        if self.attention:
            return self.cv7(self.adaff(b, self.eca(a)))
        return self.cv7(torch.cat((a, b), 1))


class BiFPNCFusion(nn.Module):
    """One BiFPNC fusion node, paper Eq. (3)-(7).

    Inputs x = [x0, x1, (x2)] at the same resolution; x0 is the shallow (skip) feature. Any input whose channel
    count differs from ``c`` is first projected by a 1x1 Conv (the neck mixes widths; Eq. 4 needs equal shapes).
        w' = relu(w) / (sum relu(w) + eps)       Eq. (3), w learnable, initialised to 1, eps = 1e-4
        y  = sum_i w'_i x_i                      Eq. (4)
        y' = SiLU(y)                             Eq. (5)
        z  = concat(x0, y')                      Eq. (6)
        out = Conv(z)                            Eq. (7), a 1x1 Conv+BN+SiLU, 2c -> 2c channels
    The 2c output replaces the plain concat of YOLOv5's neck, so the following C3 block is unchanged.
    """

    def __init__(self, in_channels: list[int], c: int, eps: float = 1e-4):
        super().__init__()
        self.proj = nn.ModuleList(nn.Identity() if ci == c else Conv(ci, c, 1) for ci in in_channels)
        self.w = nn.Parameter(torch.ones(len(in_channels)))
        self.eps = eps
        self.act = nn.SiLU()
        self.conv = Conv(2 * c, 2 * c, 1)

    def normalised_weights(self) -> torch.Tensor:
        w = F.relu(self.w)
        return w / (w.sum() + self.eps)

    def forward(self, xs: list[torch.Tensor]) -> torch.Tensor:
        xs = [p(x) for p, x in zip(self.proj, xs)]
        w = self.normalised_weights()
        y = self.act(sum(w[i] * x for i, x in enumerate(xs)))
        return self.conv(torch.cat((xs[0], y), 1))


class Proto(nn.Module):
    """Mask prototypes from P3: Conv3x3(npr) -> nearest up x2 -> Conv3x3(npr) -> Conv1x1(nm): 1/4 of the input."""

    def __init__(self, c1: int, npr: int = 64, nm: int = 32):
        super().__init__()
        self.cv1 = Conv(c1, npr, 3)
        self.upsample = nn.Upsample(scale_factor=2, mode="nearest")
        self.cv2 = Conv(npr, npr, 3)
        self.cv3 = Conv(npr, nm, 1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.cv3(self.cv2(self.upsample(self.cv1(x))))
