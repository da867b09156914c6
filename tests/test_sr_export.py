"""ONNX export of both SR models: model card, onnxruntime vs torch parity (1e-3) at two sizes, SuperResolver."""

import json

import numpy as np
import pytest
import torch
from omegaconf import OmegaConf

from inference.super_resolution import SuperResolver
from training.super_resolution import SuperResolutionModule

NETS = {
    "srcnn": {"_target_": "training.models.srcnn.ImprovedSRCNN", "d": 56, "s": 12, "m": 4},
    "srcnn_original": {"_target_": "training.models.srcnn.OriginalSRCNN", "n1": 64, "n2": 32},
}


def _module(name, channels, residual=True):
    torch.manual_seed(0)
    module = SuperResolutionModule(
        OmegaConf.create(NETS[name]), scale=2, channels=channels, residual=residual, export_name=name
    )
    # non-trivial weights, so that parity is not checked on a near-zero output
    for p in module.net.parameters():
        p.data.add_(0.02 * torch.randn_like(p))
    return module.eval()


@pytest.mark.parametrize("name", list(NETS))
@pytest.mark.parametrize("channels", ["y", "rgb"])
def test_onnx_parity_at_two_sizes_and_card(tmp_path, name, channels):
    import onnxruntime as ort

    module = _module(name, channels)
    card = module.export_onnx(tmp_path, name)
    assert card["task"] == "super_resolution" and card["scale"] == 2 and card["channels"] == channels
    assert card["parameters"] == sum(p.numel() for p in module.net.parameters())
    json.dumps(card)  # the card must be JSON-serialisable
    sess = ort.InferenceSession(str(tmp_path / f"{name}.onnx"), providers=["CPUExecutionProvider"])
    c = 1 if channels == "y" else 3
    for h, w in [(24, 32), (37, 53)]:
        x = torch.rand(1, c, h, w)
        with torch.no_grad():
            ref = module.net(x).numpy()
        out = sess.run(None, {"lr": x.numpy()})[0]
        assert out.shape == (1, c, 2 * h, 2 * w)
        assert np.abs(out - ref).max() < 1e-3


@pytest.mark.parametrize("channels", ["y", "rgb"])
@pytest.mark.parametrize("residual", [True, False])
def test_super_resolver_matches_the_training_module(tmp_path, channels, residual):
    module = _module("srcnn", channels, residual)
    card = module.export_onnx(tmp_path, "srcnn")
    (tmp_path / "srcnn.json").write_text(json.dumps(card))
    resolver = SuperResolver(tmp_path / "srcnn.onnx")
    rgb = (np.random.default_rng(0).random((30, 40, 3)) * 255).astype(np.uint8)
    out = resolver(rgb)
    assert out.shape == (60, 80, 3) and out.dtype == np.uint8
    with torch.no_grad():
        ref = module.upscale(torch.from_numpy(rgb.transpose(2, 0, 1)[None].astype(np.float32) / 255))
    ref = np.clip(ref[0].numpy().transpose(1, 2, 0) * 255, 0, 255)
    border = 3  # OpenCV and torch bicubic differ only in how they treat the image border (chroma in y mode)
    diff = np.abs(out.astype(float) - ref)[border:-border, border:-border]
    assert diff.mean() < 0.6 and diff.max() <= 3.0


def test_super_resolver_rejects_bad_input(tmp_path):
    module = _module("srcnn", "y")
    (tmp_path / "srcnn.json").write_text(json.dumps(module.export_onnx(tmp_path, "srcnn")))
    resolver = SuperResolver(tmp_path / "srcnn.onnx")
    with pytest.raises(ValueError, match="RGB uint8"):
        resolver(np.zeros((10, 10), np.uint8))
    with pytest.raises(ValueError, match="RGB uint8"):
        resolver(np.zeros((10, 10, 3), np.float32))
    with pytest.raises(FileNotFoundError, match="training.export"):
        SuperResolver(tmp_path / "missing.onnx")


def test_channels_and_loss_are_checked():
    from datasets.errors import ConfigError

    with pytest.raises(ConfigError, match="model.channels"):
        SuperResolutionModule(OmegaConf.create(NETS["srcnn"]), channels="ycbcr")
    with pytest.raises(ConfigError, match="model.loss"):
        SuperResolutionModule(OmegaConf.create(NETS["srcnn"]), loss="huber")
