"""``SuperResolver``: the exported (improved or original) SRCNN in onnxruntime, RGB uint8 in, RGB uint8 out (x k).

The model card (``<name>.json`` beside ``<name>.onnx``, written by ``python -m training.export``) says the scale and
the channel mode. In ``y`` mode the network sees the luma Y = 0.299R + 0.587G + 0.114B and the chroma is upscaled
bicubically, computed as ``bicubic_rgb + (sr_y - Y(bicubic_rgb))`` (the same identity the training module uses).
A ``residual`` card means the network predicts HR - bicubic(LR), so the output is ``bicubic + network``.
"""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np


class SuperResolver:
    """``SuperResolver("models/srcnn.onnx")(rgb)`` -> the k x upscaled RGB image."""

    def __init__(self, model_path: str | Path, card_path: str | Path | None = None, threads: int = 2):
        import onnxruntime as ort

        self.model_path = Path(model_path)
        card_path = Path(card_path) if card_path else self.model_path.with_suffix(".json")
        if not self.model_path.exists():
            raise FileNotFoundError(
                f"{self.model_path} not found; export it with python -m training.export checkpoint=..."
            )
        if not card_path.exists():
            raise FileNotFoundError(
                f"model card {card_path} not found; it is written by python -m training.export"
            )
        self.card = json.loads(card_path.read_text())
        if self.card.get("task") != "super_resolution":
            raise ValueError(f"{card_path}: task is {self.card.get('task')!r}, not 'super_resolution'")
        self.scale = int(self.card["scale"])
        self.channels = self.card["channels"]
        self.residual = bool(self.card.get("residual", False))  # network output = HR - bicubic(LR)
        self.y_weights = np.asarray(self.card.get("y_weights", (0.299, 0.587, 0.114)), dtype=np.float32)
        opts = ort.SessionOptions()
        opts.intra_op_num_threads = int(threads)
        opts.inter_op_num_threads = 1
        self.session = ort.InferenceSession(str(self.model_path), opts, providers=["CPUExecutionProvider"])
        self.input_name = self.session.get_inputs()[0].name

    def run_network(self, x: np.ndarray) -> np.ndarray:
        """Raw network call: (1, c, H, W) float32 in [0, 1] -> (1, c, kH, kW)."""
        return self.session.run(None, {self.input_name: x})[0]

    def __call__(self, rgb: np.ndarray) -> np.ndarray:
        """RGB uint8 (H, W, 3) -> RGB uint8 (kH, kW, 3)."""
        if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8:
            raise ValueError(
                f"SuperResolver expects an RGB uint8 image (H, W, 3), got {rgb.dtype} {rgb.shape}"
            )
        h, w = rgb.shape[:2]
        base = None
        if self.residual or self.channels == "y":
            # float resize: the bicubic overshoot is kept until the final clip, as in training
            base = cv2.resize(
                rgb.astype(np.float32), (w * self.scale, h * self.scale), interpolation=cv2.INTER_CUBIC
            )
        if self.channels == "rgb":
            x = np.ascontiguousarray(rgb.transpose(2, 0, 1)[None], dtype=np.float32) / 255.0
            out = self.run_network(x)[0].transpose(1, 2, 0) * 255.0
            if self.residual:
                out += base
        else:
            y = (rgb.astype(np.float32) @ self.y_weights) / 255.0
            sr_y = self.run_network(y[None, None])[0, 0] * 255.0
            out = base + (sr_y if self.residual else sr_y - base @ self.y_weights)[..., None]
        return np.clip(out + 0.5, 0, 255).astype(np.uint8)
