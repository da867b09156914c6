"""``GraspDetector``: the exported grasp network (onnxruntime) + decoding -> ``Grasp2D`` in image pixels.

Built from the model card written by ``python -m training.export`` (``from_card``), it never imports
``training``. Three entry points:

- ``detect(image)``: an image already in the network's input form (size x size);
- ``detect_on_target(rgb_full, mask)``: the paper's multi-stage form, the crop built by
  ``datasets.grasp_crop.isolate_target``; grasps come back in full-frame pixels;
- ``detect_on_scene(rgb_full)``: the letterboxed full frame; grasps in full-frame pixels.

An empty mask, a target touching the image border, or no peak above the card's decoding threshold gives a
``NoGraspableRegion`` result (falsy, with a reason), never an exception from deep inside numpy.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from datasets.grasp_crop import (
    NoGraspableRegion,
    NoGraspableRegionError,
    isolate_target,
    letterbox_scene,
    network_input,
    target_problem,
)
from inference.grasp_decode import GraspRect, decode
from inference.grasp_pose import Grasp2D


class GraspCardError(ValueError):
    """The model card and the ONNX model do not fit together (or the card is unreadable)."""


def _rect_to_grasp(r: GraspRect, dx: float = 0.0, dy: float = 0.0, scale: float = 1.0) -> Grasp2D:
    return Grasp2D(
        center_px=((r.cx - dx) / scale, (r.cy - dy) / scale), angle_rad=float(r.angle) % np.pi,
        width_px=r.width / scale, score=float(r.score), jaw_size_px=r.height / scale,
    )  # fmt: skip


class GraspDetector:
    def __init__(self, onnx_path: str | Path, card: dict, threads: int = 2):
        import onnxruntime as ort

        self.card, self.path = card, Path(onnx_path)
        so = ort.SessionOptions()
        so.intra_op_num_threads, so.inter_op_num_threads = int(threads), 1
        so.log_severity_level = 3
        self.session = ort.InferenceSession(str(self.path), so, providers=["CPUExecutionProvider"])
        self._check()
        inp = card["input"]
        self.size, self.fill, self.form = int(inp["size"]), int(inp["fill"]), inp["form"]
        self.use_depth = inp["channels"].startswith("rgbd")
        self.context_px = int(inp.get("context_px", 0))  # > 0: the target in context + a mask channel
        self.kind = card["decode_kind"]
        self.decode_cfg = dict(card.get("decode", {}))
        self.output_names = [o.name for o in self.session.get_outputs()]

    @classmethod
    def from_card(cls, card_json_path: str | Path, threads: int = 2) -> GraspDetector:
        p = Path(card_json_path)
        if not p.is_file():
            raise GraspCardError(
                f"{p}: no such model card; export one with python -m training.export checkpoint=..."
            )
        try:
            card = json.loads(p.read_text())
        except json.JSONDecodeError as err:
            raise GraspCardError(f"{p}: not a JSON model card ({err})") from err
        if card.get("task") != "grasp":
            raise GraspCardError(f"{p}: task={card.get('task')!r}, not a grasp model card")
        onnx = p.parent / card.get("onnx", p.with_suffix(".onnx").name)
        if not onnx.is_file():
            raise GraspCardError(f"{p}: its ONNX model {onnx} is missing; re-export the checkpoint")
        return cls(onnx, card, threads)

    def _check(self) -> None:
        """The card's input shape and output names must be the ONNX model's."""
        where = f"{self.path} vs its card"
        inputs = self.session.get_inputs()
        if len(inputs) != 1 or inputs[0].name != self.card["input"]["name"]:
            raise GraspCardError(
                f"{where}: ONNX inputs {[i.name for i in inputs]} != card input {self.card['input']['name']!r}"
            )
        want, got = self.card["input"]["shape"][1:], list(inputs[0].shape[1:])
        if [int(v) for v in want] != [v if isinstance(v, int) else -1 for v in got]:
            raise GraspCardError(f"{where}: ONNX input shape {got} != card (C, H, W) {want}; re-export")
        names = [o.name for o in self.session.get_outputs()]
        if sorted(names) != sorted(self.card["outputs"]):
            raise GraspCardError(
                f"{where}: ONNX outputs {names} != card outputs {sorted(self.card['outputs'])}"
            )

    # ----------------------------------------------------------------------------------------------- core
    def raw(
        self, image: np.ndarray, depth: np.ndarray | None = None, mask: np.ndarray | None = None
    ) -> dict[str, np.ndarray]:
        """Network outputs (batch squeezed) for an image in the input form (``mask``: the target's mask in it,
        needed by a context-form model)."""
        if image.shape[:2] != (self.size, self.size) or image.ndim != 3 or image.shape[2] != 3:
            raise ValueError(
                f"image of shape {image.shape}: the network takes ({self.size}, {self.size}, 3) uint8 RGB"
            )
        if self.use_depth and depth is None:
            raise ValueError("this model takes RGB-D input (card input.channels = rgbd): pass depth=")
        if self.context_px and mask is None:
            raise ValueError(
                f"this model takes the target in context (card input.context_px = {self.context_px}): pass mask="
            )
        x = network_input(image, depth if self.use_depth else None, mask if self.context_px else None)[None]
        outs = self.session.run(None, {self.card["input"]["name"]: x})
        return {n: o[0] for n, o in zip(self.output_names, outs)}

    def detect(
        self, image: np.ndarray, depth: np.ndarray | None = None, top_k: int = 1, mask: np.ndarray | None = None,
        decode_overrides: dict | None = None,
    ) -> list[Grasp2D]:
        """Grasps (best first) in the pixels of ``image`` (already size x size in the network's input form)."""
        return [_rect_to_grasp(r) for r in self._rects(image, depth, top_k, mask, decode_overrides)]

    def _decoding(self, decode_overrides: dict | None = None) -> dict:
        return {**self.decode_cfg, **(decode_overrides or {})}

    def _threshold(self, decode_overrides: dict | None = None) -> float:
        return float(self._decoding(decode_overrides).get("threshold", 0.0))

    def _rects(self, image, depth, top_k, mask=None, decode_overrides: dict | None = None) -> list[GraspRect]:
        rects = decode(self.raw(image, depth, mask), self.kind, top_k, **self._decoding(decode_overrides))
        thr = self._threshold(decode_overrides)
        return [r for r in rects if r.score >= thr]

    def detect_on_target(
        self, rgb_full: np.ndarray, mask: np.ndarray, depth: np.ndarray | None = None, top_k: int = 1,
        decode_overrides: dict | None = None,
    ) -> list[Grasp2D] | NoGraspableRegion:
        """The isolated-target form; grasps in full-frame pixels, or ``NoGraspableRegion``. ``decode_overrides``:
        decoding settings for this call over the card's (e.g. ``min_distance``, ``threshold`` for more
        candidates)."""
        problem = target_problem(mask)
        if problem:
            return NoGraspableRegion(problem)
        try:
            crop = isolate_target(rgb_full, mask, self.size, self.fill, depth=depth, context_px=self.context_px)
        except NoGraspableRegionError as err:
            return NoGraspableRegion(str(err))
        rects = self._rects(crop.image, crop.depth, top_k, crop.mask, decode_overrides)
        if not rects:
            return NoGraspableRegion(f"no grasp above score {self._threshold(decode_overrides)} on the target")
        ox, oy = crop.offset_xy
        return [_rect_to_grasp(r, -ox, -oy) for r in rects]

    def detect_on_scene(
        self, rgb_full: np.ndarray, depth: np.ndarray | None = None, top_k: int = 1
    ) -> list[Grasp2D]:
        """The letterboxed full-scene form; grasps in full-frame pixels (empty list when none is found)."""
        lb = letterbox_scene(rgb_full, self.size, depth=depth, fill=self.fill)
        img, scale, (px, py) = lb[:3]
        rects = self._rects(img, lb[3] if depth is not None else None, top_k)
        return [_rect_to_grasp(r, px, py, scale) for r in rects]
