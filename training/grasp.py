"""LightningModule for pixel-wise grasp detection: IAFFGA-Net (AFFGA-Net + focal loss), AFFGA-Net (BCE), GR-ConvNet.

``net`` is a Hydra node (``_target_`` training.models.affga.AFFGANet or training.models.grconvnet.GRConvNet); the
loss follows the architecture (``loss.kind`` focal | bce for AFFGA-Net; smooth-L1 for GR-ConvNet). Optimiser: Adam
lr 1e-3, halved at 1/5, 2/5, 3/5 and 4/5 of the run (the paper's epochs 100/200/300/400 of 500). The run's progress
is the larger of epochs done / max_epochs and, under ``trainer.max_time``, time spent / budget, so a time-capped
CPU recipe still goes through the same schedule. Validation and test decode the top-1 grasp of every sample
(``inference.grasp_decode``) and score it with the Cornell rectangle metric (``evaluation.grasp_metrics``):
``val/rect_acc``. Sample maps and decoded rectangles go to rerun.
"""

from __future__ import annotations

from pathlib import Path

import hydra
import numpy as np
import torch
from lightning.pytorch.callbacks import Timer
from omegaconf import DictConfig, OmegaConf

from datasets.errors import ConfigError
from datasets.grasp_maps import GraspLabel
from training.base import ExportableModule
from training.distributed import from_rank_zero
from training.losses.grasp_loss import AGALoss, GRConvLoss

AGA_OUTPUTS = ("confidence", "angle", "width")
GRCONV_OUTPUTS = ("q", "cos", "sin", "width")


def _plain(cfg) -> dict:
    if cfg is None:
        return {}
    return OmegaConf.to_container(cfg, resolve=True) if isinstance(cfg, DictConfig) else dict(cfg)


class _Deploy(torch.nn.Module):
    """What is exported: AFFGA-Net's ``forward_deploy``, GR-ConvNet's ``forward``."""

    def __init__(self, net: torch.nn.Module):
        super().__init__()
        self.net = net

    def forward(self, x):
        return self.net.forward_deploy(x) if hasattr(self.net, "forward_deploy") else self.net(x)


class GraspModule(ExportableModule):
    def __init__(
        self, net: DictConfig | dict, loss: DictConfig | dict | None = None, optim: DictConfig | dict | None = None,
        decode: DictConfig | dict | None = None, size: int = 320, depth: bool = False, form: str = "crop",
        fill: int = 0, export_name: str = "iaffga", log_samples: int = 4, monitor: str = "val/rect_acc",
        monitor_mode: str = "max", recipe_net: DictConfig | dict | None = None, context_px: int = 0,
    ):  # fmt: skip
        super().__init__()
        net = _plain(net)
        # a recipe's per-architecture net settings (experiment=grasp_cpu: the light AFFGA-Net), keyed by class name
        arch = str(net.get("_target_", "")).rsplit(".", 1)[-1]
        net |= dict(_plain(recipe_net).get(arch, {}))
        self.save_hyperparameters(
            {"net": net, "loss": _plain(loss), "optim": _plain(optim), "decode": _plain(decode),
             "size": int(size), "depth": bool(depth), "form": str(form), "fill": int(fill),
             "context_px": int(context_px) if form == "crop" else 0,
             "export_name": str(export_name), "log_samples": int(log_samples), "monitor": str(monitor),
             "monitor_mode": str(monitor_mode)}
        )  # fmt: skip
        self.in_ch = 3 + bool(depth) + bool(self.hparams.context_px)  # RGB [+ depth] [+ target mask]
        self.net = hydra.utils.instantiate(self.hparams.net, in_ch=self.in_ch)
        self.kind = "grconv" if type(self.net).__name__ == "GRConvNet" else "aga"
        loss_cfg = dict(self.hparams.loss)
        self.criterion = GRConvLoss() if self.kind == "grconv" else AGALoss(**loss_cfg)
        self.optim_cfg = {"lr": 1e-3, "milestones": [0.2, 0.4, 0.6, 0.8], "gamma": 0.5, "weight_decay": 0.0} | dict(
            self.hparams.optim
        )
        self.decode_cfg = dict(self.hparams.decode)
        self.export_name = export_name
        self.best_metrics: dict = {}
        self.data_version = ""
        self._eval: dict = {}

    # ---------------------------------------------------------------------------------------- optimisation
    def progress(self) -> float:
        """Fraction of the run done: epochs / max_epochs, or the steps (``trainer.max_steps``) or the time budget
        spent if further along."""
        t = self.trainer
        p = (t.current_epoch + t.fit_loop.epoch_loop.batch_progress.current.ready / max(t.num_training_batches, 1)) / max(
            int(t.max_epochs or 1), 1
        )
        if t.max_steps and t.max_steps > 0:
            p = max(p, t.global_step / t.max_steps)
        timer = next((c for c in t.callbacks if isinstance(c, Timer)), None)
        if timer is not None and timer._duration:  # rank 0's clock under DDP: every rank at the same lr
            p = max(p, from_rank_zero(timer.time_elapsed("train") / timer._duration))
        return min(p, 1.0)

    def configure_optimizers(self):
        o = self.optim_cfg
        opt = torch.optim.Adam(self.net.parameters(), lr=o["lr"], weight_decay=o["weight_decay"])

        def factor(_step: int) -> float:
            p = self.progress() if self._trainer is not None else 0.0
            return float(o["gamma"]) ** sum(p >= m for m in o["milestones"])

        sched = torch.optim.lr_scheduler.LambdaLR(opt, factor)
        return {"optimizer": opt, "lr_scheduler": {"scheduler": sched, "interval": "step"}}

    def training_step(self, batch: dict, batch_idx: int):
        x = batch["image"]
        if self.kind == "grconv":
            loss, items = self.criterion(*self.net(x), batch)
        else:
            loss, items = self.criterion(*self.net.forward_logits(x), batch)
        bs = x.shape[0]
        for k, v in items.items():
            self.log(f"train/{k}_loss", v, on_step=True, on_epoch=True, batch_size=bs, sync_dist=True)
        self.log("train/loss", loss.detach(), on_step=True, on_epoch=True, prog_bar=True, batch_size=bs,
                 sync_dist=True)
        return loss

    # ------------------------------------------------------------------------------------------ evaluation
    def predict_maps(self, x: torch.Tensor) -> dict[str, np.ndarray]:
        """Deployed outputs as numpy, batch first (what the ONNX model returns)."""
        with torch.no_grad():
            outs = _Deploy(self.net)(x)
        names = GRCONV_OUTPUTS if self.kind == "grconv" else AGA_OUTPUTS
        return {n: o.float().cpu().numpy() for n, o in zip(names, outs)}

    def decode_one(self, maps: dict[str, np.ndarray], i: int, top_k: int = 1):
        from inference.grasp_decode import decode

        return decode({k: v[i] for k, v in maps.items()}, self.kind, top_k, **self.decode_cfg)

    def on_validation_epoch_start(self) -> None:
        self._eval = {}  # index of the target in the split -> top-1 correct (targets with a positive only)

    on_test_epoch_start = on_validation_epoch_start

    def _eval_step(self, batch: dict, batch_idx: int, split: str) -> None:
        from evaluation.grasp_metrics import rectangle_correct

        maps = self.predict_maps(batch["image"])
        preds = []
        for i in range(batch["image"].shape[0]):
            gts = [GraspLabel.from_row(r) for r in batch["grasps"][i, : int(batch["n_grasps"][i])].tolist()]
            rects = self.decode_one(maps, i)
            preds.append(rects)
            if not gts:
                continue
            self._eval[int(batch["index"][i])] = bool(rects) and bool(rectangle_correct(rects[0], gts))
        if batch_idx == 0 and not self.trainer.sanity_checking:
            self._log_samples(batch, maps, preds, split)

    def validation_step(self, batch: dict, batch_idx: int) -> None:
        self._eval_step(batch, batch_idx, "val")

    def test_step(self, batch: dict, batch_idx: int) -> None:
        self._eval_step(batch, batch_idx, "test")

    def _epoch_end(self, split: str) -> dict:
        from training.distributed import gather_by_index

        per_target = gather_by_index(self._eval)  # under DDP: every rank's targets (the whole split)
        n = len(per_target)
        acc = sum(per_target.values()) / max(n, 1)
        self.log(f"{split}/rect_acc", acc, prog_bar=True, sync_dist=True)  # the same on every rank
        self.log(f"{split}/n_targets", float(n), sync_dist=True)
        return {f"{split}/rect_acc": acc, f"{split}/n_targets": n}

    def on_validation_epoch_end(self) -> None:
        if self.trainer.sanity_checking:
            return
        m = self._epoch_end("val")
        if m["val/rect_acc"] >= self.best_metrics.get("val/rect_acc", -1.0):
            self.best_metrics = m | {"epoch": int(self.current_epoch), "step": int(self.global_step)}

    def on_test_epoch_end(self) -> None:
        self._epoch_end("test")

    def _log_samples(self, batch: dict, maps: dict, preds: list, split: str) -> None:
        """Per sample: input | GT confidence | predicted confidence (| best angle-bin prob), rectangles drawn."""
        from training.loggers import find_rerun

        logger = find_rerun(self.trainer) if self.hparams.log_samples else None
        if logger is None or logger.experiment is None:
            return
        import rerun as rr

        from inference.grasp_decode import draw_rects

        rec = logger.experiment
        rec.set_time("step", sequence=int(self.global_step))
        conf = maps["q"] if self.kind == "grconv" else maps["confidence"]
        for i in range(min(int(self.hparams.log_samples), batch["image"].shape[0])):
            x = batch["image"][i, :3].permute(1, 2, 0).cpu().numpy()
            img = ((x - x.min()) / max(float(np.ptp(x)), 1e-6) * 255).astype(np.uint8)
            gts = [GraspLabel.from_row(r) for r in batch["grasps"][i, : int(batch["n_grasps"][i])].tolist()]
            gt_conf = (batch["q"] if self.kind == "grconv" else batch["confidence"])[i].cpu().numpy()
            tiles = [
                draw_rects(img, preds[i][:1], gts),
                _heat(gt_conf),
                _heat(np.clip(conf[i, 0], 0, 1)),
            ]
            rec.log(f"{split}/samples/{i}", rr.Image(np.concatenate(tiles, 1)))

    # ------------------------------------------------------------------------------------ checkpoint/export
    def on_fit_start(self) -> None:
        dm = getattr(self.trainer, "datamodule", None)
        if dm is not None:
            for key in ("size", "depth", "form", "fill", "context_px"):
                if hasattr(dm, key) and getattr(dm, key) != self.hparams[key]:
                    raise ConfigError(f"data.{key}={getattr(dm, key)} but model.{key}={self.hparams[key]}; set them equal")
            bins = getattr(self.net, "angle_bins", None)
            maps_bins = int(getattr(dm, "maps", {}).get("n_bins", 120))
            if bins is not None and getattr(dm, "target_maps", "aga") == "aga" and maps_bins != bins:
                raise ConfigError(
                    f"data.maps.n_bins={maps_bins} but the network has {bins} angle bins (model.net.angle_bins or "
                    "model.recipe_net.AFFGANet.angle_bins); set them equal"
                )
            self.data_version = getattr(dm, "data_version", "") or self.data_version
            summ = getattr(dm, "summaries", {})
            self.no_positive = {s: v.no_positive_targets for s, v in summ.items()}

    def on_save_checkpoint(self, checkpoint: dict) -> None:
        super().on_save_checkpoint(checkpoint)
        checkpoint["grasp_best_metrics"] = self.best_metrics
        checkpoint["grasp_data_version"] = self.data_version

    def on_load_checkpoint(self, checkpoint: dict) -> None:
        self.best_metrics = checkpoint.get("grasp_best_metrics", {})
        self.data_version = checkpoint.get("grasp_data_version", "")

    def export_onnx(self, out_dir: Path, name: str) -> dict:
        from training.grasp_export import export_grasp_onnx

        return export_grasp_onnx(self, Path(out_dir), name)


def _heat(m: np.ndarray) -> np.ndarray:
    import cv2

    u8 = (np.clip(m, 0, 1) * 255).astype(np.uint8)
    return cv2.cvtColor(cv2.applyColorMap(u8, cv2.COLORMAP_JET), cv2.COLOR_BGR2RGB)

