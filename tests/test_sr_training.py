"""A fast_dev_run of both SR models through training.train.train with the composed Hydra config on a tiny folder."""

from pathlib import Path

import cv2
import numpy as np
import pytest
from hydra import compose, initialize_config_dir
from omegaconf import open_dict

from training.train import train

CONF = str(Path(__file__).resolve().parents[1] / "conf")


def write_sr_images(folder: Path, n: int) -> Path:
    """``n`` 96x72 PNGs of coloured rectangles on grey (seeded) in ``folder``."""
    rng = np.random.default_rng(0)
    folder.mkdir(parents=True, exist_ok=True)
    for i in range(n):
        img = np.full((72, 96, 3), 50, np.uint8)
        for _ in range(5):
            x, y = int(rng.integers(0, 80)), int(rng.integers(0, 60))
            cv2.rectangle(img, (x, y), (x + 14, y + 9), tuple(int(v) for v in rng.integers(0, 255, 3)), -1)
        cv2.imwrite(str(folder / f"img_{i}.png"), img)
    return folder


@pytest.fixture
def image_folder(tmp_path):
    folder = write_sr_images(tmp_path / "images", 4)
    (folder / "labels.csv").write_text("not an image\n")
    return folder


def _cfg(model, folder, out, extra=()):
    with initialize_config_dir(config_dir=CONF, version_base="1.3"):
        cfg = compose(
            config_name="train",
            overrides=[
                f"model={model}",
                "data=sr_folder",
                f"data.root={folder}",
                "data.patch_size=16",
                "data.batch_size=4",
                "+trainer.fast_dev_run=true",
                "trainer.accelerator=cpu",
                "torch_threads=1",
                *extra,
            ],
        )
    with open_dict(cfg):
        cfg.paths.root_dir = str(out)
        cfg.paths.output_dir = str(out)
        cfg.task_name = f"test_{model}"
        cfg.model_name = model
    return cfg


@pytest.mark.parametrize(
    "model,extra", [("srcnn", ["model.channels=rgb", "model.loss=mse"]), ("srcnn_original", [])]
)
def test_fast_dev_run(tmp_path, image_folder, model, extra):
    cfg = _cfg(model, image_folder, tmp_path / "run", extra)
    assert cfg.data.scale == cfg.model.scale == 2
    with pytest.warns(UserWarning, match="labels.csv"):
        metrics = train(cfg)
    assert np.isfinite(metrics["train/loss"]) and np.isfinite(metrics["val/psnr"])


def test_short_run_writes_checkpoint_csv_and_rerun(tmp_path, image_folder):
    extra = [
        "~trainer.fast_dev_run",
        "data.patches_per_image=2",
        "trainer.max_epochs=2",
        "test=false",
        "model.crop_size=32",
    ]
    cfg = _cfg("srcnn", image_folder, tmp_path / "run", extra)
    with pytest.warns(UserWarning):
        metrics = train(cfg)
    run = tmp_path / "run"
    assert "val/psnr_gain" in metrics
    assert "val/psnr" in (run / "metrics.csv").read_text()
    assert (run / "checkpoints" / "last.ckpt").exists()
    assert (run / "run.rrd").stat().st_size > 0


def test_model_config_selects_its_data_and_paper_defaults(image_folder, tmp_path):
    with initialize_config_dir(config_dir=CONF, version_base="1.3"):
        cfg = compose(config_name="train", overrides=["model=srcnn"])
    assert cfg.data._target_ == "datasets.sr_data.SRDataModule" and cfg.data.source == "pairs"
    assert (cfg.model.net.d, cfg.model.net.s, cfg.model.net.m, cfg.model.scale) == (56, 12, 4, 2)
    assert cfg.model.monitor == "val/psnr" and cfg.model.monitor_mode == "max"
