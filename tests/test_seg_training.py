"""YOLO-EASB training: config composition, data module on tiny LabelMe scenes, CPU smoke training, overfit, export."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest
import torch
from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra
from omegaconf import open_dict

from datasets.errors import DataError
from datasets.labelme import DEFAULT_CLASS_NAMES, masks_to_labelme_shapes, write_labelme
from datasets.seg_data import SegDataModule

CONF = str(Path(__file__).resolve().parents[1] / "conf")
SEG_MODELS = ("yolo_easb", "yolov5_seg")


def make_tiny_scenes(root: Path, n: int = 4, h: int = 96, w: int = 128, seed: int = 0) -> Path:
    """n synthetic scenes in the data-contract layout: rgb.png + LabelMe JSON + splits (train = all, val/test 2)."""
    rng = np.random.default_rng(seed)
    ids = []
    for s in range(n):
        sid = f"scene_{s:06d}"
        d = root / sid
        d.mkdir(parents=True)
        img = np.full((h, w, 3), 200, np.uint8) + rng.integers(0, 20, (h, w, 3), dtype=np.uint8)
        masks, labels = [], []
        for k in range(3):
            m = np.zeros((h, w), np.uint8)
            cx, cy = 20 + 40 * k + int(rng.integers(-4, 5)), int(rng.integers(25, h - 25))
            cls = (s + k) % 3
            colour = [(220, 40, 40), (40, 160, 40), (40, 40, 220)][cls]
            if cls == 1:
                cv2.circle(m, (cx, cy), 13, 1, -1)
            else:
                cv2.rectangle(m, (cx - 14, cy - 10 - 4 * cls), (cx + 14, cy + 10 + 4 * cls), 1, -1)
            img[m.astype(bool)] = colour
            masks.append(m.astype(bool))
            labels.append(DEFAULT_CLASS_NAMES[cls])
        cv2.imwrite(str(d / "rgb.png"), img[:, :, ::-1])
        write_labelme(
            d / f"{sid}.json", masks_to_labelme_shapes(np.stack(masks), labels), d / "rgb.png", h, w
        )
        ids.append(sid)
    (root / "splits").mkdir()
    (root / "splits" / "train.txt").write_text("\n".join(ids))
    (root / "splits" / "val.txt").write_text("\n".join(ids[:2]))
    (root / "splits" / "test.txt").write_text("\n".join(ids[:2]))
    return root


def compose_cfg(overrides: list[str]):
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=CONF, version_base="1.3"):
        return compose(config_name="train", overrides=overrides, return_hydra_config=True)


@pytest.fixture(scope="module")
def tiny_root(tmp_path_factory) -> Path:
    return make_tiny_scenes(tmp_path_factory.mktemp("seg") / "tiny")


@pytest.mark.parametrize("model", SEG_MODELS)
def test_every_seg_model_config_composes(model):
    cfg = compose_cfg([f"model={model}", "experiment=seg_cpu"])
    assert cfg.model._target_ == "training.segmentation.SegmentationModule"
    assert cfg.model.monitor == "val/mask_map50" and cfg.model.monitor_mode == "max"
    assert cfg.data._target_ == "datasets.seg_data.SegDataModule"
    assert cfg.model.imgsz == cfg.data.imgsz == 320
    expected = {"yolo_easb": ("e_a_sppfcspc", "bifpnc"), "yolov5_seg": ("sppf", "fpn_pan")}[model]
    assert (cfg.model.net.spp, cfg.model.net.neck) == expected
    assert cfg.model.net.eca_gamma == 1.5 and cfg.model.net.eca_b == 1.0 and cfg.model.net.bifpn_eps == 1e-4


def test_ablation_switches_compose():
    cfg = compose_cfg(
        ["model=yolov5_seg", "model.net.spp=e_a_sppfcspc", "model.net.neck=bifpnc", "data=labelme"]
    )
    assert (cfg.model.net.spp, cfg.model.net.neck) == ("e_a_sppfcspc", "bifpnc")
    assert cfg.data.root is None
    for exp in ("seg_full", "seg_smoke"):
        assert compose_cfg(["model=yolo_easb", f"experiment={exp}"]).data.imgsz % 32 == 0


def test_missing_data_root_is_one_clear_error(tmp_path):
    dm = SegDataModule(root=str(tmp_path / "nowhere"), imgsz=128)
    with pytest.raises(DataError, match="data.root=.*does not exist"):
        dm.setup("fit")
    (tmp_path / "empty").mkdir()
    with pytest.raises(DataError, match="no LabelMe"):
        SegDataModule(root=str(tmp_path / "empty"), imgsz=128).setup("fit")
    with pytest.raises(DataError, match="data.root is not set"):
        SegDataModule(root=None, imgsz=128).setup("fit")


def test_datamodule_batches_are_consistent(tiny_root):
    dm = SegDataModule(root=str(tiny_root), imgsz=128, batch_size=4, num_workers=0, aug={"mosaic": 1.0})
    dm.setup("fit")
    assert [len(dm.records[s]) for s in ("train", "val", "test")] == [4, 2, 2]
    batch = next(iter(dm.train_dataloader()))
    imgs, t, masks = batch["images"], batch["targets"], batch["masks"]
    assert imgs.shape == (4, 3, 128, 128) and 0 <= imgs.min() and imgs.max() <= 1
    assert t.shape[1] == 6 and len(t) == len(masks) > 0
    # every target box is the tight box of its mask
    for row, m in zip(t, masks):
        ys, xs = torch.nonzero(m, as_tuple=True)
        cx, cy = (xs.min() + xs.max() + 1) / 2 / 128, (ys.min() + ys.max() + 1) / 2 / 128
        assert abs(float(row[2]) - float(cx)) < 1e-5 and abs(float(row[3]) - float(cy)) < 1e-5
    val = next(iter(dm.val_dataloader()))
    assert len(val["targets"]) == 6  # 3 instances x 2 scenes, nothing dropped without augmentation
    assert len(dm.records["val"][0].gt_rles) == 3 and "@" in dm.data_version


def _module(cfg):
    import hydra

    return hydra.utils.instantiate(cfg.model, _recursive_=False)


def test_overfit_one_batch_loss_decreases(tiny_root):
    torch.manual_seed(0)
    cfg = compose_cfg(
        ["model=yolo_easb", "model.net.head=anchor", "experiment=seg_smoke", f"data.root={tiny_root}", "data.imgsz=128"]
    )
    module = _module(cfg)
    dm = SegDataModule(root=str(tiny_root), imgsz=128, batch_size=4, num_workers=0, aug={"mosaic": 0.0})
    dm.setup("fit")
    batch = next(iter(dm.val_dataloader()))
    masks = torch.nn.functional.avg_pool2d(batch["masks"][:, None].float(), 4)[:, 0]
    opt = torch.optim.Adam(module.net.parameters(), 2e-3)
    losses = []
    for _ in range(12):
        preds, proto = module.net(batch["images"])
        loss, _ = module.criterion(preds, proto, batch["targets"], masks)
        opt.zero_grad()
        loss.backward()
        opt.step()
        losses.append(float(loss.detach()))
    assert all(np.isfinite(losses))
    assert np.mean(losses[-3:]) < 0.7 * np.mean(losses[:3]), losses


def test_two_optimizer_steps_then_export(tiny_root, tmp_path):
    """Lightning fit through the module's own SGD/warm-up/accumulation: loss finite, EMA updated, ONNX card."""
    import lightning as L

    cfg = compose_cfg(
        ["model=yolo_easb", "model.net.head=anchor", "experiment=seg_smoke", f"data.root={tiny_root}", "data.imgsz=128"]
    )
    with open_dict(cfg):
        cfg.model.optim.nbs = 2  # batch 2 -> accumulate 1: one optimizer step per batch
    module = _module(cfg)
    dm = SegDataModule(root=str(tiny_root), imgsz=128, batch_size=2, num_workers=0, aug={"mosaic": 0.0})
    before = [p.detach().clone() for p in module.net.parameters()]
    trainer = L.Trainer(
        max_epochs=1, limit_train_batches=2, limit_val_batches=1, accelerator="cpu", logger=False,
        enable_checkpointing=False, enable_progress_bar=False, enable_model_summary=False,
    )  # fmt: skip
    trainer.fit(module, datamodule=dm)
    assert trainer.global_step == 2 and int(module.ema.updates) == 2
    assert np.isfinite(float(trainer.callback_metrics["train/loss_epoch"]))
    assert any(not torch.equal(a, b) for a, b in zip(before, module.net.parameters()))
    assert 0.0 <= float(trainer.callback_metrics["val/mask_map50"]) <= 1.0
    card = module.export_onnx(tmp_path, "tiny")
    assert (tmp_path / "tiny.onnx").stat().st_size > 100_000
    # the square letterbox at the training imgsz, what the training-time test used
    assert card["classes"] == list(DEFAULT_CLASS_NAMES) and card["input_size"] == [128, 128]
    assert (
        card["strides"] == [8, 16, 32] and np.array(card["anchors"]).shape == (3, 3, 2) and card["nm"] == 32
    )
    json.dumps(card)


def test_fast_dev_run_through_train_entry_point(tiny_root, tmp_path):
    from training.train import train

    cfg = compose_cfg(
        ["model=yolo_easb", "experiment=seg_smoke", f"data.root={tiny_root}", "data.imgsz=128",
         f"hydra.run.dir={tmp_path}", "+trainer.fast_dev_run=true"]
    )  # fmt: skip
    from hydra.core.hydra_config import HydraConfig

    HydraConfig.instance().set_config(cfg)
    with open_dict(cfg):
        cfg.paths.output_dir = str(tmp_path)
    metrics = train(cfg)
    assert np.isfinite(metrics["train/loss_step"])
    assert "val/mask_map50" in metrics


def test_labelme_folder_without_splits_is_split_by_seed(tmp_path):
    root = make_tiny_scenes(tmp_path / "user", n=6)
    import shutil

    shutil.rmtree(root / "splits")
    dm = SegDataModule(root=str(root), imgsz=128, val_fraction=0.2, test_fraction=0.2, seed=0)
    dm.setup("fit")
    sizes = {s: len(dm.records[s]) for s in ("train", "val", "test")}
    assert sizes == {"train": 4, "val": 1, "test": 1}
    ids = [r.scene_id for s in ("train", "val", "test") for r in dm.records[s]]
    assert len(set(ids)) == 6


def test_augmentation_keeps_masks_boxes_and_keypoints_together():
    from datasets.seg_transforms import Sample, apply_transform, build_transform

    rng = np.random.default_rng(1)
    ins = np.zeros((96, 128), np.uint16)
    ins[10:40, 10:50], ins[50:90, 70:110] = 1, 2
    kps = np.array(
        [[30.0, 25.0, 10.0], [90.0, 70.0, 45.0]], np.float32
    )  # one grasp centre inside each instance
    sample = Sample(
        rng.integers(0, 255, (96, 128, 3), dtype=np.uint8), ins, np.array([3, 7]), kps, np.array([0, 1])
    )
    tf = build_transform(128, augment=True, degrees=30.0, fliplr=0.5, flipud=0.5, mosaic=1.0)
    for _ in range(10):
        out = apply_transform(tf, sample, [sample, sample, sample])
        assert len(out["masks"]) == len(out["class_ids"]) == len(out["boxes"])
        assert set(out["class_ids"].tolist()) <= {3, 7}
        for m, b in zip(out["masks"], out["boxes"]):
            ys, xs = np.nonzero(m)
            assert (b == [xs.min(), ys.min(), xs.max() + 1, ys.max() + 1]).all()
        for (x, y, _), k in zip(out["keypoints"], out["keypoint_instance"]):
            m = out["masks"][k]
            yi, xi = min(max(int(round(y)), 0), 127), min(max(int(round(x)), 0), 127)
            assert m[
                max(yi - 2, 0) : yi + 3, max(xi - 2, 0) : xi + 3
            ].any()  # the keypoint stays on its instance


def test_close_mosaic_reaches_persistent_workers(tiny_root):
    """After close_mosaic() the (forked, persistent) worker builds single-scene images: <= 3 instances each."""
    torch.manual_seed(0)
    dm = SegDataModule(root=str(tiny_root), imgsz=128, batch_size=4, num_workers=1, aug={"mosaic": 1.0})
    dm.setup("fit")
    loader = dm.train_dataloader()

    def max_instances_per_image() -> int:
        counts = [0]
        for _ in range(3):
            for batch in loader:
                counts += torch.bincount(batch["targets"][:, 0].long()).tolist()
        return max(counts)

    assert max_instances_per_image() > 3  # mosaic tiles 4 scenes of 3 drugs each
    assert dm.close_mosaic() and not dm.close_mosaic()
    assert max_instances_per_image() <= 3


def test_experiments_set_top_level_keys_and_the_command_line_wins():
    """conf/train.yaml lists ``_self_`` first, so an experiment's torch_threads / test reach the run."""
    cfg = compose_cfg(["model=yolo_easb", "experiment=seg_protocol25"])
    assert cfg.torch_threads == 1 and cfg.test is True and cfg.trainer.max_time == "00:00:25:00"
    assert cfg.data.val_subset == 100 and cfg.trainer.check_val_every_n_epoch == 1
    assert compose_cfg(["model=yolo_easb", "experiment=seg_recipe90"]).torch_threads == 2
    assert compose_cfg(["model=yolo_easb", "experiment=seg_smoke"]).test is False
    cli = compose_cfg(["model=yolo_easb", "experiment=seg_recipe45", "torch_threads=1", "model.net.head=anchor_free"])
    assert cli.torch_threads == 1 and cli.model.net.head == "anchor_free"
