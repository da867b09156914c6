"""LightningModule for YOLOv5-seg / YOLO-EASB: YOLOv5 scratch optimisation, EMA, pycocotools validation, ONNX.

Optimisation follows YOLOv5's train loop (manual optimisation so it can be exact): SGD Nesterov with three
parameter groups (decayed weights; BN/other 1-D weights and biases without decay), per-iteration warm-up of
lr / momentum / accumulation over max(warmup_epochs * nb, warmup_min_iters) iterations, cosine or linear lr
decay per epoch, gradient accumulation to the nominal batch (64), grad-norm clip 10, and an EMA of the weights
that validation, checkpoints' best-by-mask-mAP50 and ONNX export use.
"""

from __future__ import annotations

import contextlib
import copy
import io
import math
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
from lightning.pytorch.callbacks import Timer
from lightning.pytorch.trainer.states import TrainerFn
from omegaconf import DictConfig, ListConfig, OmegaConf

from datasets.coco import CATEGORY_OFFSET, predictions_to_coco
from datasets.seg_data import resolve_classes
from training.base import ExportableModule
from training.distributed import from_rank_zero
from training.ema import ModelEMA
from training.loggers import find_rerun
from training.losses import YoloSegLoss
from training.losses.yolo_af_seg_loss import AnchorFreeSegLoss
from training.models.yolo_easb import YoloSeg


def _plain(cfg) -> dict:
    if cfg is None:
        return {}
    return OmegaConf.to_container(cfg, resolve=True) if isinstance(cfg, DictConfig) else dict(cfg)


class SegmentationModule(ExportableModule):
    """``net``: YoloSeg kwargs; ``loss``: YoloSegLoss gains (anchor head); ``loss_af``: AnchorFreeSegLoss gains
    and assigner (``net.head=anchor_free``); ``optim``: YOLOv5 hyp; ``val``: NMS thresholds."""

    def __init__(
        self,
        net: DictConfig | dict | None = None,
        loss: DictConfig | dict | None = None,
        loss_af: DictConfig | dict | None = None,
        optim: DictConfig | dict | None = None,
        ema: DictConfig | dict | None = None,
        val: DictConfig | dict | None = None,
        classes: list[str] | None = None,
        imgsz: int = 640,
        export_size: tuple[int, int] | None = None,
        export_name: str = "yolo_easb",
        log_samples: int = 4,
        monitor: str = "val/mask_map50",
        monitor_mode: str = "max",
        compile: bool = False,
        channels_last: bool = False,
    ):
        super().__init__()
        if isinstance(classes, ListConfig):
            classes = OmegaConf.to_container(classes, resolve=True)
        # plain containers only, so checkpoints load with torch.load(weights_only=True) (ckpt_path= resume)
        self.save_hyperparameters(
            {
                "net": _plain(net), "loss": _plain(loss), "loss_af": _plain(loss_af), "optim": _plain(optim),
                "ema": _plain(ema),
                "val": _plain(val), "classes": classes, "imgsz": int(imgsz),
                "export_size": None if export_size is None else [int(x) for x in export_size],
                "export_name": str(export_name),
                "log_samples": int(log_samples), "monitor": str(monitor), "monitor_mode": str(monitor_mode),
                "compile": bool(compile), "channels_last": bool(channels_last),
            }
        )  # fmt: skip
        self.automatic_optimization = False
        self.class_names = resolve_classes(classes)
        self.net_cfg = _plain(net)
        self.net = YoloSeg(nc=len(self.class_names), **self.net_cfg)
        if self.net.head_kind == "anchor":
            self.criterion = YoloSegLoss(
                self.net.anchors, self.net.strides, len(self.class_names), self.net.nm, imgsz, **_plain(loss)
            )
            self.loss_names = ("box", "seg", "obj", "cls")
        else:
            self.criterion = AnchorFreeSegLoss(
                self.net.strides, len(self.class_names), self.net.nm, self.net.head.reg_max, **_plain(loss_af)
            )
            self.loss_names = AnchorFreeSegLoss.item_names
        self.optim_cfg = {
            "name": "sgd", "lr0": 0.01, "lrf": 0.01, "momentum": 0.937, "weight_decay": 5e-4, "nesterov": True,
            "warmup_epochs": 3.0, "warmup_min_iters": 100, "warmup_momentum": 0.8, "warmup_bias_lr": 0.1,
            "schedule": "cosine", "nbs": 64, "grad_clip": 10.0,
        } | _plain(optim)  # fmt: skip
        ema_cfg = {"decay": 0.9999, "tau": 2000.0} | _plain(ema)
        self.ema = ModelEMA(self.net, **ema_cfg)
        self.val_cfg = {
            "conf": 0.001,
            "iou": 0.6,
            "max_det": 300,
            "pr_conf": 0.25,
            "plot_conf": 0.25,
        } | _plain(val)
        self.export_name = export_name
        self.imgsz = int(imgsz)
        self.best_metrics: dict = {}
        self.data_version = ""
        self._last_opt_step = -1
        self._eval: dict = {}
        self.compile, self.channels_last = bool(compile), bool(channels_last)
        self._train_forward = None  # the (compiled) training forward, kept out of the module tree

    @property
    def ema_model(self) -> YoloSeg:
        """The EMA copy of the network (what validation and export use)."""
        return self.ema.module

    def setup(self, stage: str) -> None:
        dm = getattr(self.trainer, "datamodule", None)
        if dm is not None and hasattr(dm, "classes"):
            if list(dm.classes) != self.class_names:
                from datasets.errors import ConfigError

                raise ConfigError(
                    f"data.classes {list(dm.classes)} differ from model.classes {self.class_names}; set them equal"
                )
            if getattr(dm, "imgsz", self.imgsz) != self.imgsz:
                from datasets.errors import ConfigError

                raise ConfigError(f"data.imgsz={dm.imgsz} but model.imgsz={self.imgsz}; set them equal")

    # ----------------------------------------------------------------------------------------- optimisation
    def _batch_size(self) -> int:
        dm = getattr(self.trainer, "datamodule", None)
        return int(getattr(dm, "batch_size", 16))

    def configure_optimizers(self):
        o = self.optim_cfg
        decay, no_decay, bias = [], [], []
        for name, p in self.net.named_parameters():
            if name.endswith(".bias"):
                bias.append(p)
            elif p.ndim <= 1:  # BN weights, BiFPN/ADaFF fusion weights
                no_decay.append(p)
            else:
                decay.append(p)
        bs = self._batch_size()
        accumulate = max(round(o["nbs"] / bs), 1)
        wd = o["weight_decay"] * bs * accumulate / o["nbs"]
        groups = [
            {"params": no_decay, "weight_decay": 0.0, "kind": "no_decay"},
            {"params": decay, "weight_decay": wd, "kind": "decay"},
            {"params": bias, "weight_decay": 0.0, "kind": "bias"},
        ]
        if o["name"] == "sgd":
            opt = torch.optim.SGD(groups, lr=o["lr0"], momentum=o["momentum"], nesterov=o["nesterov"])
        elif o["name"] == "adamw":  # what ultralytics' optimizer=auto picks for short runs (< 10k iterations)
            opt = torch.optim.AdamW(groups, lr=o["lr0"], betas=(o["momentum"], 0.999))
        else:
            from datasets.errors import ConfigError

            raise ConfigError(f"model.optim.name={o['name']!r}: choose sgd or adamw")
        for g in opt.param_groups:
            g["initial_lr"] = o["lr0"]
        return opt

    def progress(self, epoch: int) -> float:
        """Fraction of the run done: epoch / max_epochs, or, when ``trainer.max_time`` is set and further along,
        the fraction of that time budget spent (so a time-capped CPU run still anneals to lrf)."""
        p = epoch / max(int(self.trainer.max_epochs or 1), 1)
        timer = next((c for c in self.trainer.callbacks if isinstance(c, Timer)), None)
        if timer is not None and timer._duration:  # rank 0's clock under DDP: every rank at the same lr
            p = max(p, from_rank_zero(timer.time_elapsed("train") / timer._duration))
        return min(p, 1.0)

    def lr_factor(self, epoch: int) -> float:
        """YOLOv5 lf: cosine 1 -> lrf over the run (``progress``), or linear."""
        o, x = self.optim_cfg, self.progress(epoch)
        if o["schedule"] == "linear":
            return (1 - x) * (1.0 - o["lrf"]) + o["lrf"]
        return ((1 - math.cos(x * math.pi)) / 2) * (o["lrf"] - 1) + 1

    def _schedule(self, opt, ni: int, nb: int, epoch: int) -> int:
        """Set lr and momentum for iteration ni; return the gradient accumulation count."""
        o = self.optim_cfg
        nominal = max(round(o["nbs"] / self._batch_size()), 1)
        nw = max(round(o["warmup_epochs"] * nb), o["warmup_min_iters"]) if o["warmup_epochs"] > 0 else -1
        lf = self.lr_factor(epoch)
        for g in opt.param_groups:
            target = g["initial_lr"] * lf
            if ni <= nw:
                start = o["warmup_bias_lr"] if g["kind"] == "bias" else 0.0
                g["lr"] = float(np.interp(ni, [0, nw], [start, target]))
                if "momentum" in g:  # SGD only (AdamW keeps its betas, as ultralytics does)
                    g["momentum"] = float(np.interp(ni, [0, nw], [o["warmup_momentum"], o["momentum"]]))
            else:
                g["lr"] = target
                if "momentum" in g:
                    g["momentum"] = o["momentum"]
        if ni <= nw:
            return max(1, int(np.interp(ni, [0, nw], [1, nominal]).round()))
        return nominal

    def _training_forward(self):
        """``self.net``, or once per run ``torch.compile(self.net)`` (inductor; measured +12% img/s on 2 CPU
        cores for YOLO-EASB-n, after ~60 s of compiling). Validation and export use the uncompiled EMA copy."""
        if self._train_forward is None:
            # NHWC weights for oneDNN (+5% img/s measured); the parameters stay the same objects
            if self.channels_last:
                self.net.to(memory_format=torch.channels_last)
            # via __dict__: an nn.Module attribute would be registered and duplicated in the state dict
            self.__dict__["_train_forward"] = torch.compile(self.net) if self.compile else self.net
        return self._train_forward

    def training_step(self, batch: dict, batch_idx: int):
        opt = self.optimizers()
        nb = max(int(self.trainer.num_training_batches), 1)
        ni = batch_idx + nb * self.current_epoch
        accumulate = self._schedule(opt.optimizer, ni, nb, self.current_epoch)
        images = batch["images"]
        if self.channels_last:
            images = images.contiguous(memory_format=torch.channels_last)
        out = self._training_forward()(images)  # anchor: (raw, proto); anchor-free: (raw, coefs, proto)
        proto = out[-1]
        masks = (
            F.avg_pool2d(batch["masks"][:, None].float(), 4)[:, 0] if len(batch["masks"]) else batch["masks"]
        )
        masks = masks.reshape(-1, *proto.shape[2:]).float()
        loss, items = self.criterion(*out, batch["targets"], masks)
        self.manual_backward(loss)
        if ni - self._last_opt_step >= accumulate:
            if self.optim_cfg["grad_clip"]:
                torch.nn.utils.clip_grad_norm_(self.net.parameters(), self.optim_cfg["grad_clip"])
            opt.step()
            opt.zero_grad()
            self.ema.update(self.net)
            self._last_opt_step = ni
        bs = batch["images"].shape[0]
        for name, v in zip(self.loss_names, items):
            self.log(f"train/{name}_loss", v, on_step=True, on_epoch=True, batch_size=bs, sync_dist=True)
        self.log("train/loss", items.sum(), on_step=True, on_epoch=True, prog_bar=True, batch_size=bs, sync_dist=True)
        self.log("train/lr", opt.optimizer.param_groups[1]["lr"], on_step=True, batch_size=bs)
        return loss.detach()

    # ------------------------------------------------------------------------------------------- evaluation
    def on_validation_epoch_start(self) -> None:
        self._eval = {"dets": [], "boxes": [], "seen": set()}

    on_test_epoch_start = on_validation_epoch_start

    def _val_split(self) -> str:
        """"val" during fit (the ``data.val_subset`` scenes, if set); "val_full" for ``trainer.validate``,
        which sees the whole split."""
        return "val" if self.trainer.state.fn == TrainerFn.FITTING else "val_full"

    def validation_step(self, batch: dict, batch_idx: int) -> None:
        self._eval_step(batch, batch_idx, self._val_split())

    def test_step(self, batch: dict, batch_idx: int) -> None:
        self._eval_step(batch, batch_idx, "test")

    def _eval_step(self, batch: dict, batch_idx: int, split: str) -> None:
        from inference.segmentation_post import assemble_masks, non_max_suppression, scale_boxes

        v = self.val_cfg
        pred, proto = self.ema_model(batch["images"])
        pred, proto = pred.float().cpu().numpy(), proto.float().cpu().numpy()
        dets = non_max_suppression(
            pred, v["conf"], v["iou"], v["max_det"], nm=self.net.nm, objectness=self.net.objectness
        )
        input_hw = tuple(batch["images"].shape[2:])
        for i, (det, meta) in enumerate(zip(dets, batch["meta"])):
            image_id = int(meta["index"]) + 1
            self._eval["seen"].add(int(meta["index"]))
            masks = assemble_masks(
                proto[i], det[:, 6:], det[:, :4], input_hw, meta["orig_hw"], meta["ratio"], meta["pad"]
            )
            cls = det[:, 5].astype(np.int64)
            self._eval["dets"] += predictions_to_coco(image_id, masks, det[:, 4], cls)
            boxes = scale_boxes(det[:, :4], meta["ratio"], meta["pad"], meta["orig_hw"])
            self._eval["boxes"] += [
                {"image_id": image_id, "category_id": int(c) + CATEGORY_OFFSET, "score": float(s),
                 "bbox": [float(b[0]), float(b[1]), float(b[2] - b[0]), float(b[3] - b[1])]}
                for b, s, c in zip(boxes, det[:, 4], cls)
            ]  # fmt: skip
        if batch_idx == 0:
            self._log_samples(batch, dets, proto, split)

    def _ground_truth(self, split: str) -> dict:
        dm = self.trainer.datamodule
        records = dm.records.get(split.removesuffix("_full")) or dm.records["val"]
        images, anns = [], []
        from pycocotools import mask as mask_utils

        for idx in sorted(self._eval["seen"]):
            rec = records[idx]
            images.append({"id": idx + 1, "height": rec.orig_hw[0], "width": rec.orig_hw[1]})
            for k, rle in enumerate(rec.gt_rles):
                anns.append({
                    "id": len(anns) + 1, "image_id": idx + 1, "segmentation": rle, "iscrowd": 0,
                    "category_id": int(rec.sample.class_ids[k]) + CATEGORY_OFFSET,
                    "area": float(mask_utils.area(rle)), "bbox": [float(x) for x in mask_utils.toBbox(rle)],
                })  # fmt: skip
        cats = [{"id": i + CATEGORY_OFFSET, "name": n} for i, n in enumerate(self.class_names)]
        return {"images": images, "annotations": anns, "categories": cats}

    def _gather_eval(self) -> None:
        """Under DDP: every rank's detections, so that the metrics are of the whole split
        (``training.distributed``); one process: nothing to do."""
        from training.distributed import gather_by_index, world_size

        if world_size() == 1:
            return
        per_image: dict = {i: ([], []) for i in self._eval["seen"]}
        for d in self._eval["dets"]:
            per_image[d["image_id"] - 1][0].append(d)
        for b in self._eval["boxes"]:
            per_image[b["image_id"] - 1][1].append(b)
        merged = gather_by_index(per_image)
        self._eval = {"dets": [d for dets, _ in merged.values() for d in dets],
                      "boxes": [b for _, boxes in merged.values() for b in boxes], "seen": set(merged)}  # fmt: skip

    def _eval_epoch_end(self, split: str) -> dict:
        from evaluation.coco_eval import evaluate

        self._gather_eval()
        gt = self._ground_truth(split)
        m = evaluate(
            gt, self._eval["dets"], self.class_names, self.val_cfg["pr_conf"], self.val_cfg["max_det"]
        )
        metrics = {
            f"{split}/mask_map50": m["map50"],
            f"{split}/mask_map50_95": m["map"],
            f"{split}/box_map50": _box_map50(gt, self._eval["boxes"], self.val_cfg["max_det"]),
            f"{split}/precision": m["precision"],
            f"{split}/recall": m["recall"],
        }
        for name, ap in zip(self.class_names, m["per_class_map50"]):
            if not math.isnan(ap):
                metrics[f"{split}_ap50/{name}"] = ap
        main = f"{split}/mask_map50"
        self.log(main, metrics[main], prog_bar=True, sync_dist=True)  # the same on every rank (_gather_eval)
        self.log_dict({k: v for k, v in metrics.items() if k != main}, sync_dist=True)
        return metrics

    def on_validation_epoch_end(self) -> None:
        if self.trainer.sanity_checking:
            return
        split = self._val_split()
        metrics = self._eval_epoch_end(split)
        if split != "val":
            return
        key = self.hparams.monitor
        better = (lambda a, b: a > b) if self.hparams.monitor_mode == "max" else (lambda a, b: a < b)
        if key in metrics and (key not in self.best_metrics or better(metrics[key], self.best_metrics[key])):
            self.best_metrics = {k: float(v) for k, v in metrics.items()} | {
                "epoch": int(self.current_epoch), "val_scenes": len(self._eval["seen"])
            }

    def on_test_epoch_end(self) -> None:
        self._eval_epoch_end("test")

    def _log_samples(self, batch: dict, dets: list, proto: np.ndarray, split: str) -> None:
        logger = find_rerun(self.trainer) if self.hparams.log_samples else None
        if logger is None:
            return
        import rerun as rr

        from inference.segmentation_post import assemble_masks, draw_detections

        rec = logger.experiment
        if rec is None:
            return
        rec.set_time("step", sequence=int(self.global_step))
        hw = tuple(batch["images"].shape[2:])
        for i in range(min(int(self.hparams.log_samples), len(dets))):
            det = dets[i][dets[i][:, 4] >= self.val_cfg["plot_conf"]]
            img = (batch["images"][i].permute(1, 2, 0).cpu().numpy() * 255).astype(np.uint8)
            masks = assemble_masks(proto[i], det[:, 6:], det[:, :4], hw, hw, (1.0, 1.0), (0.0, 0.0))
            overlay = draw_detections(
                img, det[:, :4], det[:, 4], det[:, 5].astype(int), masks, self.class_names
            )
            rec.log(f"{split}/samples/{i}", rr.Image(overlay))

    # --------------------------------------------------------------------------------------- checkpoint/export
    def on_fit_start(self) -> None:
        dm = getattr(self.trainer, "datamodule", None)
        self.data_version = getattr(dm, "data_version", "") or self.data_version

    def on_save_checkpoint(self, checkpoint: dict) -> None:
        super().on_save_checkpoint(checkpoint)
        checkpoint["seg_best_metrics"] = self.best_metrics
        checkpoint["seg_data_version"] = self.data_version

    def on_load_checkpoint(self, checkpoint: dict) -> None:
        self.best_metrics = checkpoint.get("seg_best_metrics", {})
        self.data_version = checkpoint.get("seg_data_version", "")

    def export_hw(self) -> tuple[int, int]:
        """ONNX input (H, W): ``export_size`` if set, else the square ``imgsz`` letterbox that training
        validated and tested at (the data loader pads every scene to imgsz x imgsz), so the deployed model sees
        objects at the trained scale and with the padding it was trained with. Measured on the 300 test scenes
        of data/synth/v2 (YOLO-EASB-n, seg_cpu): mask mAP50 0.905 at 320x320 (= torch's own test), 0.897 at the
        tighter 256x320 letterbox of the 640x480 frame (which is 20% fewer pixels; ``export_size=[256,320]``)."""
        if self.hparams.get("export_size"):
            return tuple(int(x) for x in self.hparams.export_size)
        return int(self.hparams.imgsz), int(self.hparams.imgsz)

    def export_onnx(self, out_dir: Path, name: str) -> dict:
        """EMA network -> ``out_dir/name.onnx`` (input "images" (B,3,H,W) RGB/255 letterboxed; outputs
        "pred" (B, N, 5+nc+nm) decoded, "proto" (B, nm, H/4, W/4)); returns the model card."""
        out_dir = Path(out_dir)
        out_dir.mkdir(parents=True, exist_ok=True)
        model = copy.deepcopy(self.ema_model).cpu().eval()
        h, w = self.export_hw()
        path = out_dir / f"{name}.onnx"
        with contextlib.redirect_stdout(io.StringIO()), torch.no_grad():
            torch.onnx.export(
                model, (torch.zeros(1, 3, h, w),), str(path), opset_version=17, dynamo=False,
                input_names=["images"], output_names=["pred", "proto"],
                dynamic_axes={"images": {0: "batch"}, "pred": {0: "batch"}, "proto": {0: "batch"}},
            )  # fmt: skip
        return {
            "task": "segmentation",
            "classes": list(self.class_names),
            "input_size": [h, w],
            "normalisation": "rgb/255",
            "letterbox": True,
            "strides": [int(s) for s in model.strides.tolist()],
            "anchors": model.anchors.tolist() if model.head_kind == "anchor" else [],
            "nm": int(model.nm),
            "head": model.head_kind,
            "objectness": bool(model.objectness),  # pred is (B, N, 5+nc+nm) with it, (B, N, 4+nc+nm) without
            "metrics": dict(self.best_metrics),
            "data_version": self.data_version,
            "model_cfg": dict(self.net_cfg) | {"nc": len(self.class_names)},
        }


def _box_map50(gt: dict, boxes: list[dict], max_det: int) -> float:
    """Box AP50 with COCOeval(iouType="bbox") on the predicted boxes (GT boxes = the masks' boxes)."""
    if not boxes or not gt["annotations"]:
        return 0.0
    from pycocotools.cocoeval import COCOeval

    from datasets.coco import load_coco

    coco_gt = load_coco(gt)
    with contextlib.redirect_stdout(io.StringIO()):
        ev = COCOeval(coco_gt, coco_gt.loadRes(boxes), iouType="bbox")
        ev.params.maxDets = [1, 10, max_det]
        ev.evaluate()
        ev.accumulate()
    p = ev.eval["precision"][0, :, :, 0, -1]
    return float(p[p > -1].mean()) if (p > -1).any() else 0.0
