"""LightningModule for x k super-resolution with the improved SRCNN or the original SRCNN (``training/models/srcnn.py``).

Colour handling (``channels``): ``y`` works on the luma Y = 0.299 R + 0.587 G + 0.114 B (full-range BT.601, OpenCV's
YCrCb) as the paper does, and takes the chroma from the bicubic upscale. Because RGB <- YCbCr is linear with unit
Y weight in every channel, "SR Y + bicubic CbCr" is exactly ``bicubic_rgb + (sr_y - Y(bicubic_rgb))``. ``rgb`` maps the
three channels directly. Inputs/outputs are in [0, 1] (pixel / 255).

``residual`` (not in the paper, on by default because the short CPU budget needs it) trains the network to predict
HR - bicubic(LR): the same layers, the same cost in ``y`` mode (the bicubic image is needed for the chroma anyway),
and it starts from bicubic quality instead of from a blank image. ``model.residual=false`` is the paper's output.

Validation PSNR (the monitored ``val/psnr``) is a quick torch PSNR on Y with a ``scale``-pixel border crop, for
model selection only; the reported PSNR/SSIM come from skimage in ``evaluation/reports/super_resolution.py``.
"""

from __future__ import annotations

import math
import os
import time
from pathlib import Path

import hydra
import numpy as np
import torch
import torch.nn.functional as F
from omegaconf import DictConfig, OmegaConf

from datasets.errors import ConfigError
from training.base import ExportableModule

Y_WEIGHTS = (0.299, 0.587, 0.114)


def rgb_to_y(rgb: torch.Tensor) -> torch.Tensor:
    """(N, 3, H, W) -> (N, 1, H, W) full-range BT.601 luma."""
    w = rgb.new_tensor(Y_WEIGHTS).view(1, 3, 1, 1)
    return (rgb * w).sum(1, keepdim=True)


def bicubic(lr: torch.Tensor, scale: int) -> torch.Tensor:
    return F.interpolate(lr, scale_factor=scale, mode="bicubic", align_corners=False)


def psnr_y(sr_rgb: torch.Tensor, hr_rgb: torch.Tensor, border: int) -> torch.Tensor:
    """PSNR in dB per image on Y, ``border`` pixels cropped each side (inputs (N, 3, H, W) in [0, 1])."""
    a, b = rgb_to_y(sr_rgb.clamp(0, 1)), rgb_to_y(hr_rgb)
    if border:
        a, b = a[..., border:-border, border:-border], b[..., border:-border, border:-border]
    mse = (a - b).pow(2).flatten(1).mean(1).clamp_min(1e-10)
    return -10.0 * torch.log10(mse)


class SuperResolutionModule(ExportableModule):
    """Trains ``net`` (a DictConfig with ``_target_`` in training.models.srcnn) to map LR patches to HR patches."""

    def __init__(
        self,
        net: DictConfig,
        scale: int = 2,
        channels: str = "rgb",
        residual: bool = True,
        loss: str = "l1",
        lr: float = 1e-3,
        weight_decay: float = 0.0,
        lr_min_ratio: float = 0.1,
        time_budget_min: float | None = None,
        export_name: str = "srcnn",
        monitor: str = "val/psnr",
        monitor_mode: str = "max",
        log_crops: bool = True,
        crop_size: int = 128,
    ):
        super().__init__()
        self.save_hyperparameters()
        if channels not in ("y", "rgb"):
            raise ConfigError(f"model.channels={channels!r}: use 'y' (luma only, chroma bicubic) or 'rgb'")
        if loss not in ("l1", "mse"):
            raise ConfigError(f"model.loss={loss!r}: use 'l1' or 'mse'")
        self.scale, self.channels, self.export_name = int(scale), channels, export_name
        self.residual = bool(residual)
        net_cfg = OmegaConf.to_container(net, resolve=True) if isinstance(net, DictConfig) else dict(net)
        self.net = hydra.utils.instantiate(net_cfg, channels=1 if channels == "y" else 3, scale=self.scale)
        self.loss_fn = F.l1_loss if loss == "l1" else F.mse_loss
        self.card_extras: dict = {}
        self._val_psnr: dict[int, tuple[float, float]] = {}  # image index -> (PSNR-Y of the SR, of bicubic)

    # ------------------------------------------------------------------ forward in RGB
    def upscale(self, lr_rgb: torch.Tensor) -> torch.Tensor:
        """(N, 3, H, W) -> (N, 3, kH, kW) in [0, 1] (unclamped), doing the Y/CbCr handling in ``y`` mode."""
        base = bicubic(lr_rgb, self.scale)
        if self.channels == "rgb":
            return self.net(lr_rgb) + (base if self.residual else 0)
        sr_y = self.net(rgb_to_y(lr_rgb))
        return base + (sr_y if self.residual else sr_y - rgb_to_y(base))

    def forward(self, lr: torch.Tensor) -> torch.Tensor:
        return self.net(lr)

    # ------------------------------------------------------------------ training
    def training_step(self, batch, batch_idx):
        lr, hr = batch["lr"], batch["hr"]
        if self.channels == "y":
            lr, hr = rgb_to_y(lr), rgb_to_y(hr)
        target = hr - bicubic(lr, self.scale) if self.residual else hr
        loss = self.loss_fn(self.net(lr), target)
        self.log("train/loss", loss, prog_bar=True, on_step=True, on_epoch=False)
        return loss

    def configure_optimizers(self):
        """Adam with a cosine decay to ``lr * lr_min_ratio`` over the run. With ``time_budget_min`` (a wall-clock
        recipe) the progress is the larger of steps done / max steps and minutes elapsed / budget, so the LR has
        decayed when the time cap stops training."""
        opt = torch.optim.Adam(self.parameters(), lr=self.hparams.lr, weight_decay=self.hparams.weight_decay)
        total = max(1, int(self.trainer.estimated_stepping_batches)) if self.trainer else 1
        budget_s = 60.0 * self.hparams.time_budget_min if self.hparams.time_budget_min else None
        start = time.monotonic()
        floor = self.hparams.lr_min_ratio

        def factor(step: int) -> float:
            progress = step / total
            if budget_s:
                progress = max(progress, (time.monotonic() - start) / budget_s)
            return floor + (1 - floor) * 0.5 * (1 + math.cos(math.pi * min(1.0, progress)))

        sched = torch.optim.lr_scheduler.LambdaLR(opt, factor)
        return {"optimizer": opt, "lr_scheduler": {"scheduler": sched, "interval": "step"}}

    # ------------------------------------------------------------------ validation / test
    def _eval_step(self, batch, prefix: str, batch_idx: int):
        lr, hr = batch["lr"], batch["hr"]
        sr = self.upscale(lr)
        base = bicubic(lr, self.scale)
        index = batch.get("index", torch.arange(len(lr)) + len(self._val_psnr)).tolist()
        for i, p, b in zip(index, psnr_y(sr, hr, self.scale).tolist(), psnr_y(base, hr, self.scale).tolist()):
            self._val_psnr[int(i)] = (p, b)
        if prefix == "val" and batch_idx == 0 and self.hparams.log_crops:
            self._log_crops(lr[0], base[0], sr[0], hr[0])

    def validation_step(self, batch, batch_idx):
        self._eval_step(batch, "val", batch_idx)

    def test_step(self, batch, batch_idx):
        self._eval_step(batch, "test", batch_idx)

    def _end_epoch(self, prefix: str) -> None:
        from training.distributed import gather_by_index

        per_image = gather_by_index(self._val_psnr)  # under DDP: every rank's images (the whole split)
        self._val_psnr = {}
        if not per_image:
            return
        psnr, base = (torch.tensor(v, dtype=torch.float64).mean().float() for v in zip(*per_image.values()))
        self.log(f"{prefix}/psnr", psnr, prog_bar=True, sync_dist=True)  # the same on every rank
        self.log(f"{prefix}/psnr_bicubic", base, sync_dist=True)
        self.log(f"{prefix}/psnr_gain", psnr - base, prog_bar=True, sync_dist=True)
        if prefix == "val" and not self.trainer.sanity_checking:
            self._record_val(float(psnr), float(base))

    def _record_val(self, psnr: float, base: float) -> None:
        best = self.card_extras.get("val_psnr_y")
        if best is None or psnr > best:
            self.card_extras.update(
                val_psnr_y=round(psnr, 3), val_psnr_y_bicubic=round(base, 3), step=int(self.global_step)
            )
        dm = getattr(self.trainer, "datamodule", None)
        if dm is not None and hasattr(dm, "data_version") and "data_version" not in self.card_extras:
            self.card_extras["data_version"] = dm.data_version

    def on_validation_epoch_end(self) -> None:
        self._end_epoch("val")

    def on_test_epoch_end(self) -> None:
        self._end_epoch("test")

    def _log_crops(self, lr, base, sr, hr) -> None:
        """Side-by-side LR (nearest) | bicubic | SR | HR crop of the first validation image, to rerun."""
        from training.loggers import find_rerun

        logger = find_rerun(self.trainer)
        if logger is None or self.trainer.sanity_checking:
            return
        import rerun as rr

        k, c = self.scale, self.hparams.crop_size
        h, w = hr.shape[-2:]
        c = min(c, h, w) // k * k
        y0, x0 = (h - c) // 2 // k * k, (w - c) // 2 // k * k
        lr_up = F.interpolate(lr[None], scale_factor=k, mode="nearest")[0]
        tiles = [t[:, y0 : y0 + c, x0 : x0 + c] for t in (lr_up, base, sr, hr)]
        strip = torch.cat(tiles, dim=2).clamp(0, 1).mul(255).round().byte().permute(1, 2, 0).cpu().numpy()
        rec = logger.experiment
        rec.set_time("step", sequence=int(self.global_step))
        rec.log("val/crops_lr_bicubic_sr_hr", rr.Image(np.ascontiguousarray(strip)))

    # ------------------------------------------------------------------ checkpoint + export
    def on_save_checkpoint(self, checkpoint: dict) -> None:
        super().on_save_checkpoint(checkpoint)
        checkpoint["sr_card_extras"] = dict(self.card_extras)

    def on_load_checkpoint(self, checkpoint: dict) -> None:
        self.card_extras = dict(checkpoint.get("sr_card_extras", {}))

    def export_onnx(self, out_dir: Path, name: str) -> dict:
        """``out_dir/<name>.onnx``: input ``lr`` (1, c, H, W) float32 in [0, 1], output ``sr`` (1, c, kH, kW);
        H and W are dynamic. The card says how to build the input and use the output."""
        out_dir = Path(out_dir)
        out_dir.mkdir(parents=True, exist_ok=True)
        c = 1 if self.channels == "y" else 3
        net = self.net.eval().cpu()
        dummy = torch.rand(1, c, 60, 80)
        tmp = out_dir / f".{name}.onnx.tmp"
        with torch.no_grad():
            torch.onnx.export(
                net,
                (dummy,),
                str(tmp),
                input_names=["lr"],
                output_names=["sr"],
                dynamic_axes={
                    "lr": {0: "batch", 2: "height", 3: "width"},
                    "sr": {0: "batch", 2: "height_k", 3: "width_k"},
                },
                opset_version=17,
                dynamo=False,
            )
        os.replace(tmp, out_dir / f"{name}.onnx")
        metrics = {k: v for k, v in self.card_extras.items() if k.startswith("val_")}
        return {
            "task": "super_resolution",
            "architecture": type(self.net).__name__,
            "net": OmegaConf.to_container(self.hparams.net, resolve=True)
            if isinstance(self.hparams.net, DictConfig)
            else dict(self.hparams.net),
            "scale": self.scale,
            "channels": self.channels,
            "residual": self.residual,
            "input": {
                "name": "lr",
                "shape": ["batch", c, "height", "width"],
                "dtype": "float32",
                "range": [0, 1],
            },
            "output": {
                "name": "sr",
                "shape": ["batch", c, f"{self.scale}*height", f"{self.scale}*width"],
                "clip": [0, 1],
            },
            "normalisation": "pixel / 255, no mean/std",
            "residual_note": "sr = output + bicubic(input): the network predicts the detail bicubic misses"
            if self.residual
            else "sr = output",
            "colour": (
                "input is the luma Y = 0.299R + 0.587G + 0.114B of the LR RGB image; chroma (CbCr) is upscaled "
                "bicubically: rgb_out = bicubic_rgb + (sr_y - Y(bicubic_rgb))"
                if self.channels == "y"
                else "input and output are RGB"
            ),
            "y_weights": list(Y_WEIGHTS),
            "metrics": metrics,
            "metrics_note": "validation PSNR on Y (full-range BT.601) with a scale-pixel border crop, best epoch",
            "data_version": self.card_extras.get("data_version", "unknown"),
            "parameters": sum(p.numel() for p in self.net.parameters()),
        }
