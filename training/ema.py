"""YOLOv5-style exponential moving average of model weights: d = decay * (1 - exp(-updates / tau))."""

from __future__ import annotations

import copy
import math

import torch
from torch import nn


class ModelEMA(nn.Module):
    """Holds an eval-mode copy of ``model``; ``update(model)`` after each optimizer step. Buffers are copied."""

    def __init__(self, model: nn.Module, decay: float = 0.9999, tau: float = 2000.0):
        super().__init__()
        self.module = copy.deepcopy(model).eval()
        for p in self.module.parameters():
            p.requires_grad_(False)
        self.decay, self.tau = decay, tau
        self.register_buffer("updates", torch.zeros((), dtype=torch.long))

    def current_decay(self) -> float:
        return self.decay * (1 - math.exp(-int(self.updates) / self.tau))

    @torch.no_grad()
    def update(self, model: nn.Module) -> None:
        self.updates += 1
        d = self.current_decay()
        msd = model.state_dict()
        for k, v in self.module.state_dict().items():
            if v.dtype.is_floating_point:
                v.mul_(d).add_(msd[k].detach(), alpha=1 - d)
            else:
                v.copy_(msd[k])

    def forward(self, *args, **kwargs):
        return self.module(*args, **kwargs)
