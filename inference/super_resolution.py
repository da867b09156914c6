"""``SuperResolver``: the exported (improved or original) SRCNN in onnxruntime, RGB uint8 in, RGB uint8 out (x k).

The model card (``<name>.json`` beside ``<name>.onnx``, written by ``python -m training.export``) says the scale and
the channel mode. In ``y`` mode the network sees the luma Y = 0.299R + 0.587G + 0.114B and the chroma is upscaled
bicubically, computed as ``bicubic_rgb + (sr_y - Y(bicubic_rgb))`` (the same identity the training module uses).
A ``residual`` card means the network predicts HR - bicubic(LR), so the output is ``bicubic + network``.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from datasets.errors import DataError
from datasets.json_io import read_json


def _read_card(card_path: Path) -> dict:
    """The SR model card, checked: task, scale (int >= 1), channels (rgb / y), residual (bool), y_weights (3)."""
    card = read_json(card_path, "model card", "re-export the model with python -m training.export")
    if not isinstance(card, dict):
        raise DataError(f"{card_path}: a model card must be a JSON object, got {type(card).__name__}")
    if card.get("task") != "super_resolution":
        raise DataError(f"{card_path}: task is {card.get('task')!r}, not 'super_resolution'")
    scale, channels = card.get("scale"), card.get("channels")
    if not (isinstance(scale, int) and not isinstance(scale, bool) and 1 <= scale <= 16):
        raise DataError(f"{card_path}: field 'scale' must be an int in 1..16, got {str(scale)[:40]}")
    if channels not in ("rgb", "y"):
        raise DataError(f"{card_path}: field 'channels' must be 'rgb' or 'y', got {channels!r}")
    if not isinstance(card.get("residual", False), bool):
        raise DataError(f"{card_path}: field 'residual' must be true or false, got {card['residual']!r}")
    try:
        y = np.asarray(card.get("y_weights", (0.299, 0.587, 0.114)), dtype=np.float64)
        ok = y.shape == (3,) and bool(np.isfinite(y).all())
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise DataError(
            f"{card_path}: field 'y_weights' must be 3 finite numbers, got {card.get('y_weights')!r}"
        )
    return card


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
        self.card = card = _read_card(card_path)
        self.scale, self.channels = card["scale"], card["channels"]
        self.residual = card.get("residual", False)  # network output = HR - bicubic(LR)
        self.y_weights = np.asarray(card.get("y_weights", (0.299, 0.587, 0.114)), dtype=np.float32)
        opts = ort.SessionOptions()
        opts.intra_op_num_threads = int(threads)
        opts.inter_op_num_threads = 1
        try:
            self.session = ort.InferenceSession(
                str(self.model_path), opts, providers=["CPUExecutionProvider"]
            )
        except Exception as e:  # onnxruntime's InvalidProtobuf, InvalidArgument, ... (RuntimeErrors)
            raise DataError(
                f"{self.model_path}: not a loadable ONNX model ({type(e).__name__}: {str(e).splitlines()[0][:200]}); "
                "re-export it with python -m training.export"
            ) from None
        inputs = self.session.get_inputs()
        c = 1 if self.channels == "y" else 3
        if len(inputs) != 1 or len(inputs[0].shape) != 4 or inputs[0].shape[1] != c:
            got = [(i.name, i.shape) for i in inputs]
            raise DataError(
                f"{self.model_path}: expected one input (1, {c}, H, W) for the card's channels={self.channels!r} "
                f"({card_path}), got {got}; is this the ONNX of another model?"
            )
        want = (card.get("input") or {}).get("name", "lr") if isinstance(card.get("input"), dict) else "lr"
        if inputs[0].name != want:
            raise DataError(
                f"{self.model_path}: its input is {inputs[0].name!r} but the card {card_path} says {want!r}; "
                "is this the ONNX of another model?"
            )
        self.input_name = inputs[0].name

    def run_network(self, x: np.ndarray) -> np.ndarray:
        """Raw network call: (1, c, H, W) float32 in [0, 1] -> (1, c, kH, kW)."""
        try:
            out = self.session.run(None, {self.input_name: x})[0]
        except Exception as e:  # onnxruntime rejects the input (shape, dtype): say which model
            raise DataError(f"{self.model_path}: onnxruntime failed on input {tuple(x.shape)} ({e})") from None
        want = (*x.shape[:2], x.shape[2] * self.scale, x.shape[3] * self.scale)
        if out.shape != want:
            raise DataError(
                f"{self.model_path}: the network gave {tuple(out.shape)} for input {tuple(x.shape)}, not {want}; "
                f"its card says scale={self.scale}: is the card of another model?"
            )
        return out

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
