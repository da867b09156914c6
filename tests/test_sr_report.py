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


def test_natural_photos_gain_and_worse_count():
    """score_photos against bicubic: bicubic itself gains 0 and is never worse; a blurred, dimmed bicubic is worse
    on every photo; the clean degradation is the exact area downscale."""
    import cv2

    from evaluation.reports.sr_natural import load_photos, score_photos

    photos = [(n, im[:96, :128]) for n, im in load_photos(["chelsea", "camera"])]
    assert all(im.shape == (96, 128, 3) and im.dtype == np.uint8 for _, im in photos)

    def bicubic(lr):
        return cv2.resize(lr, (lr.shape[1] * 2, lr.shape[0] * 2), interpolation=cv2.INTER_CUBIC)

    seen = []
    methods = {
        "same": bicubic,
        "blurred": lambda lr: cv2.GaussianBlur(bicubic(lr), (0, 0), 2.0) // 2 + 60,  # blurred and dimmed
        "spy": lambda lr: seen.append(lr) or bicubic(lr),
    }
    degradations = {"generator": {"blur_sigma": [0.5, 1.2], "noise_sigma": [1.0, 4.0]}, "clean": {}}
    res = score_photos(methods, photos, degradations, scale=2)
    for d in degradations:
        m = res[d]["methods"]
        assert m["same"]["psnr_gain"] == pytest.approx(0.0) and m["same"]["worse"] == 0
        assert m["blurred"]["psnr_gain"] < 0 and m["blurred"]["worse"] == 2 and res[d]["n"] == 2
        assert set(m["blurred"]["per_photo_gain"]) == {"chelsea", "camera"}
    clean_lr = seen[len(photos) :]  # the second degradation's LR inputs
    area = cv2.resize(photos[0][1], (64, 48), interpolation=cv2.INTER_AREA)
    assert np.array_equal(clean_lr[0], area) and not np.array_equal(seen[0], area)


def test_natural_photo_config_errors_name_the_key(tmp_path):
    from datasets.errors import ConfigError, DataError
    from evaluation.reports.sr_natural import load_photos

    with pytest.raises(ConfigError, match="report.natural.images"):
        load_photos(["lena"])
    with pytest.raises(DataError, match="report.natural.folder"):
        load_photos(None, str(tmp_path / "nowhere"))


def test_report_with_natural_photos_prints_both_degradations(tmp_path, capsys):
    data = tmp_path / "data"
    _make_scenes(data)
    improved = _export(tmp_path, "srcnn", "training.models.srcnn.ImprovedSRCNN", d=8, s=4, m=1)
    cfg = OmegaConf.create(
        {
            "checkpoint": str(improved),
            "seed": 0,
            "report_dir": str(tmp_path / "out"),
            "report": {
                "module": "super_resolution", "improved": None, "original": None, "segmenter": None,
                "data_root": str(data), "source": "pairs", "split": "test", "max_images": None, "threads": 1,
                "runtime_lr_size": [64, 48], "runtime_repeats": 1, "figure_images": 1, "crop_size": 32,
                "synthetic_target_db": 3.0,
                "natural": {
                    "enabled": True, "images": ["chelsea"], "folder": None,
                    "degradations": {"generator": {"blur_sigma": [0.5, 1.2], "noise_sigma": [1.0, 4.0]},
                                     "clean": {"blur_sigma": 0.0, "noise_sigma": 0.0}},
                },
            },
        }
    )  # fmt: skip
    text = report.run(cfg).read_text()
    assert "## Natural photographs" in text and "### `generator`" in text and "### `clean`" in text
    assert "on the synthetic test split" in text and "`clean` degradation" in text
    metrics = json.loads((tmp_path / "out" / "metrics.json").read_text())
    nat = metrics["natural"]
    assert set(nat) == {"generator", "clean"} and nat["clean"]["methods"]["Improved SRCNN"]["worse"] in (0, 1)
    out = capsys.readouterr().out
    assert "natural photos, generator: Improved SRCNN" in out and "natural photos, clean:" in out
