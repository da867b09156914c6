"""``Segmenter``: an exported YOLO-EASB / YOLOv5-seg ONNX model plus its post-processing, on onnxruntime.

ONNX contract (written by ``training.segmentation.SegmentationModule.export_onnx``):
- input ``images`` float32 (1, 3, H, W): letterboxed RGB / 255;
- output ``pred`` (1, N, 5 + nc + nm): xywh in input pixels, sigmoid objectness, sigmoid class scores, nm raw
  mask coefficients; output ``proto`` (1, nm, H/4, W/4). The anchor-free head (card ``"objectness": false``)
  has no objectness column: ``pred`` (1, N, 4 + nc + nm).
The JSON model card beside the ONNX gives classes, input_size, normalisation, strides, anchors, nm, objectness.

    seg = Segmenter.from_card("models/yolo_easb.onnx")
    dets = seg(rgb)             # rgb: HxWx3 uint8
    dets.masks.shape            # (n, H, W) bool
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from inference.segmentation_post import (
    PRED_CONF,
    PRED_IOU,
    VAL_MAX_DET,
    assemble_masks,
    draw_detections,
    letterbox,
    non_max_suppression,
    scale_boxes,
)


@dataclass
class Detections:
    """Instances found in one image, in original-image pixels, sorted by descending score."""

    boxes: np.ndarray  # (n, 4) float32 xyxy
    scores: np.ndarray  # (n,) float32, obj × cls
    class_ids: np.ndarray  # (n,) int64
    class_names: list[str]  # (n,) names of class_ids
    masks: np.ndarray  # (n, H, W) bool
    timings_ms: dict[str, float] = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.scores)

    def above(self, conf: float) -> Detections:
        """The detections with score >= conf."""
        keep = self.scores >= conf
        return Detections(
            self.boxes[keep],
            self.scores[keep],
            self.class_ids[keep],
            [n for n, k in zip(self.class_names, keep) if k],
            self.masks[keep],
            dict(self.timings_ms),
        )

    def draw(self, rgb: np.ndarray, all_class_names: list[str]) -> np.ndarray:
        """An RGB overlay of masks, boxes and labels (colours by class id)."""
        return draw_detections(rgb, self.boxes, self.scores, self.class_ids, self.masks, all_class_names)


def _read_card(card_path: Path) -> dict:
    from datasets.errors import DataError
    from datasets.json_io import read_json

    if not card_path.is_file() and not card_path.is_dir():
        raise DataError(
            f"model card {card_path} not found; export the model with "
            "`python -m training.export checkpoint=... out=models/`, which writes it beside the .onnx"
        )
    card = read_json(card_path, "model card", "re-export the model with python -m training.export")
    if not isinstance(card, dict):
        raise DataError(
            f"model card {card_path}: expected a JSON object, got {type(card).__name__}; re-export it"
        )
    classes = card.get("classes")
    if not isinstance(classes, list) or not classes or not all(isinstance(c, str) and c for c in classes):
        raise DataError(f"model card {card_path}: field 'classes' must be the list of class names")
    _card_ints(card_path, card)
    return card


def _card_ints(card_path: Path, card: dict) -> None:
    """Check the card's numeric fields (the message names the card and the field)."""
    from datasets.errors import DataError

    def positive_int(v) -> bool:
        return isinstance(v, int) and not isinstance(v, bool) and v > 0

    if "nm" in card and not positive_int(card["nm"]):
        raise DataError(f"model card {card_path}: field 'nm' must be a positive int, got {card['nm']!r}")
    strides = card.get("strides")
    if strides is not None and not (isinstance(strides, list) and all(positive_int(v) for v in strides)):
        raise DataError(
            f"model card {card_path}: field 'strides' must be a list of positive ints, got {strides!r}"
        )
    size = card.get("input_size")
    ok = positive_int(size) or (
        isinstance(size, list) and len(size) == 2 and all(positive_int(v) for v in size)
    )
    if size is not None and not ok:
        raise DataError(
            f"model card {card_path}: field 'input_size' must be an int or [h, w] > 0, got {size!r}"
        )
    norm = card.get("normalisation") or card.get("normalization")
    if norm is not None and not isinstance(norm, str):  # a string ("rgb/255") describes the plain /255 input
        try:
            mean = np.asarray(norm.get("mean", [0.0] * 3), dtype=np.float64)
            std = np.asarray(norm.get("std", [1.0] * 3), dtype=np.float64)
            ok = mean.shape == std.shape == (3,) and bool(np.isfinite(mean).all() and np.isfinite(std).all())
            ok = ok and bool((std > 0).all())
        except (AttributeError, TypeError, ValueError):
            ok = False
        if not ok:
            raise DataError(
                f"model card {card_path}: field 'normalisation' must hold 3 finite 'mean' and 3 finite 'std' > 0 "
                f"values, got {norm!r:.120}"
            )


def _input_hw(value) -> tuple[int, int]:
    if isinstance(value, int):
        return value, value
    if isinstance(value, (list, tuple)) and len(value) == 2:
        return int(value[0]), int(value[1])
    from datasets.errors import DataError

    raise DataError(f"model card field 'input_size' must be an int or [h, w], got {value!r}")


class Segmenter:
    """Letterbox -> ONNX forward -> class-aware NMS -> masks in original pixels."""

    def __init__(
        self,
        onnx_path: str | Path,
        card: dict,
        conf: float = PRED_CONF,
        iou: float = PRED_IOU,
        max_det: int = VAL_MAX_DET,
        imgsz: int | tuple[int, int] | None = None,
        threads: int = 2,
        multi_label: bool = False,
        providers: list[str] | None = None,
        spin: bool = False,
    ):
        import onnxruntime as ort

        from datasets.errors import DataError

        onnx_path = Path(onnx_path)
        if not onnx_path.is_file():
            raise DataError(f"ONNX model {onnx_path} not found; export it with `python -m training.export`")
        opts = ort.SessionOptions()
        opts.intra_op_num_threads = int(threads)
        opts.inter_op_num_threads = 1
        opts.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
        # Idle worker threads spin by default; on a shared, oversubscribed CPU that burns the cores the
        # other thread needs. spin=True is slightly faster on an otherwise idle machine.
        opts.add_session_config_entry("session.intra_op.allow_spinning", "1" if spin else "0")
        try:
            self.session = ort.InferenceSession(
                str(onnx_path), sess_options=opts, providers=providers or ["CPUExecutionProvider"]
            )
        except (
            Exception
        ) as e:  # onnxruntime's InvalidProtobuf, InvalidArgument, NoSuchFile, ... (RuntimeErrors)
            raise DataError(
                f"{onnx_path}: not a loadable ONNX model ({type(e).__name__}: {str(e).splitlines()[0][:200]}); "
                "re-export it with `python -m training.export`"
            ) from None
        names_in = [i.name for i in self.session.get_inputs()]
        names_out = [o.name for o in self.session.get_outputs()]
        if names_in != ["images"] or not {"pred", "proto"} <= set(names_out):
            raise DataError(
                f"{onnx_path}: expected input 'images' and outputs 'pred', 'proto', got {names_in} -> {names_out}; "
                "re-export it with SegmentationModule.export_onnx"
            )
        self.onnx_path = onnx_path
        self.card = card
        self.class_names: list[str] = [str(c) for c in card["classes"]]
        self.nm = int(card.get("nm", 32))
        self.objectness = bool(card.get("objectness", True))  # cards before the anchor-free head: YOLOv5's
        self.stride = int(max(card.get("strides") or [32]))
        norm = card.get("normalisation") or card.get("normalization") or {}
        self.mean = np.asarray(
            norm.get("mean", [0.0, 0.0, 0.0]) if isinstance(norm, dict) else [0.0] * 3, np.float32
        )
        self.std = np.asarray(
            norm.get("std", [1.0, 1.0, 1.0]) if isinstance(norm, dict) else [1.0] * 3, np.float32
        )
        shape = self.session.get_inputs()[0].shape  # [1, 3, H, W]; H, W are strings when dynamic
        self.dynamic = not all(isinstance(d, int) for d in shape[2:])
        if imgsz is None:
            imgsz = card.get("input_size") or (shape[2:] if not self.dynamic else 640)
        self.imgsz = _input_hw(imgsz if isinstance(imgsz, int) else tuple(imgsz))
        if not self.dynamic and self.imgsz != tuple(shape[2:]):
            raise DataError(f"{onnx_path} has a fixed input {shape[2:]}; imgsz={self.imgsz} cannot be used")
        self.conf, self.iou, self.max_det, self.multi_label = conf, iou, max_det, multi_label

    @classmethod
    def from_card(cls, path: str | Path, **kwargs) -> Segmenter:
        """``path`` is the ``.onnx`` (card: same stem, ``.json``) or the card (ONNX: its 'onnx' field or same stem)."""
        from datasets.errors import DataError

        path = Path(path)
        if path.suffix == ".json":
            card = _read_card(path)
            onnx_path = Path(str(card["onnx"])) if card.get("onnx") else path.with_suffix(".onnx")
            if not onnx_path.exists() and (path.parent / onnx_path.name).exists():
                onnx_path = path.parent / onnx_path.name
            if card.get("onnx") and not onnx_path.exists():
                raise DataError(
                    f"model card {path}: its 'onnx' file {card['onnx']} is not found (nor beside the card); "
                    "fix the field or put the .onnx beside the card"
                )
        else:
            onnx_path, card = path, _read_card(path.with_suffix(".json"))
        return cls(onnx_path, card, **kwargs)

    def preprocess(self, rgb: np.ndarray) -> tuple[np.ndarray, tuple[float, float], tuple[float, float]]:
        """HxWx3 uint8 RGB -> (1, 3, h, w) float32 network input, ratio, pad."""
        from datasets.errors import DataError

        if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8:
            raise DataError(f"Segmenter expects an HxWx3 uint8 RGB image, got {rgb.dtype} {rgb.shape}")
        img, ratio, pad = letterbox(rgb, self.imgsz, stride=self.stride, auto=self.dynamic)
        x = img.astype(np.float32) / 255.0
        if self.mean.any() or (self.std != 1).any():
            x = (x - self.mean) / self.std
        return np.ascontiguousarray(x.transpose(2, 0, 1)[None]), ratio, pad

    def __call__(self, rgb: np.ndarray) -> Detections:
        import time

        t0 = time.perf_counter()
        x, ratio, pad = self.preprocess(rgb)
        t1 = time.perf_counter()
        pred, proto = self.session.run(["pred", "proto"], {"images": x})
        t2 = time.perf_counter()
        k = 5 if self.objectness else 4
        if pred.shape[2] != k + len(self.class_names) + self.nm:
            from datasets.errors import DataError

            raise DataError(
                f"{self.onnx_path}: 'pred' has {pred.shape[2]} channels but the card lists "
                f"{len(self.class_names)} classes, nm={self.nm} and objectness={self.objectness} "
                f"(expected {k + len(self.class_names) + self.nm})"
            )
        det = non_max_suppression(
            pred, self.conf, self.iou, self.max_det, nm=self.nm, multi_label=self.multi_label,
            objectness=self.objectness,
        )[0]  # fmt: skip
        masks = assemble_masks(proto[0], det[:, 6:], det[:, :4], x.shape[2:], rgb.shape[:2], ratio, pad)
        t3 = time.perf_counter()
        class_ids = det[:, 5].astype(np.int64)
        return Detections(
            boxes=scale_boxes(det[:, :4], ratio, pad, rgb.shape[:2]),
            scores=det[:, 4].copy(),
            class_ids=class_ids,
            class_names=[self.class_names[c] for c in class_ids],
            masks=masks,
            timings_ms={"pre": (t1 - t0) * 1e3, "onnx": (t2 - t1) * 1e3, "post": (t3 - t2) * 1e3},
        )
