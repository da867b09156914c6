"""The super-resolution report end to end on a tiny scene folder with freshly exported (untrained) models."""

import json

import numpy as np
import pytest
import torch
from omegaconf import OmegaConf

from evaluation.reports import super_resolution as report
from evaluation.sr_metrics import psnr_ssim_y
from tests.test_sr_data import _make_scenes
from training.super_resolution import SuperResolutionModule


def _export(tmp_path, name, target, **net):
    torch.manual_seed(0)
    module = SuperResolutionModule(OmegaConf.create({"_target_": target, **net}), export_name=name).eval()
    card = module.export_onnx(tmp_path, name)
    (tmp_path / f"{name}.json").write_text(json.dumps(card))
    return tmp_path / f"{name}.onnx"


def test_report_writes_table_figure_and_says_segmentation_was_not_run(tmp_path):
    data = tmp_path / "data"
    _make_scenes(data)
    improved = _export(tmp_path, "srcnn", "training.models.srcnn.ImprovedSRCNN", d=16, s=4, m=1)
    original = _export(tmp_path, "srcnn_original", "training.models.srcnn.OriginalSRCNN", n1=8, n2=4)
    cfg = OmegaConf.create(
        {
            "checkpoint": str(improved),
            "seed": 0,
            "report_dir": str(tmp_path / "out"),
            "report": {
                "module": "super_resolution",
                "improved": None,
                "original": str(original),
                "segmenter": None,
                "data_root": str(data),
                "source": "pairs",
                "split": "test",
                "max_images": None,
                "threads": 2,
                "runtime_lr_size": [64, 48],
                "runtime_repeats": 2,
                "figure_images": 1,
                "crop_size": 32,
            },
        }
    )
    path = report.run(cfg)
    text = path.read_text()
    for row in ("| Bicubic |", "| Original SRCNN |", "| Improved SRCNN |"):
        assert row in text
    assert "Not run: no segmentation model" in text
    assert (tmp_path / "out" / "sr_crops.png").stat().st_size > 0
    metrics = json.loads((tmp_path / "out" / "metrics.json").read_text())
    assert metrics["n_images"] == 1 and np.isfinite(metrics["quality"]["Bicubic"]["psnr"])


def test_missing_model_is_a_config_error(tmp_path):
    from datasets.errors import ConfigError

    cfg = OmegaConf.create(
        {"checkpoint": None, "report_dir": str(tmp_path), "report": {"improved": None, "original": None}}
    )
    with pytest.raises(ConfigError, match="checkpoint="):
        report.run(cfg)


def test_psnr_ssim_on_y_with_border_crop():
    rng = np.random.default_rng(0)
    hr = rng.integers(0, 256, (40, 40, 3)).astype(np.uint8)
    assert psnr_ssim_y(hr, hr, 2)[1] == pytest.approx(1.0)
    noisy = hr.copy()
    noisy[:2] = 0  # damage only inside the cropped border
    assert np.isinf(psnr_ssim_y(noisy, hr, 2)[0])
    worse = np.clip(hr.astype(int) + rng.integers(-20, 21, hr.shape), 0, 255).astype(np.uint8)
    assert 20 < psnr_ssim_y(worse, hr, 2)[0] < 35
