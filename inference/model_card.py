"""Check an exported ONNX model against its JSON model card: the card's inputs and outputs are the model's, one
forward pass on zeros gives outputs of the shapes the card promises, and (for the shipped ``weights/``) the card
records where the model came from. Torch-free: onnxruntime and the card only.

    from inference.model_card import check_model
    check_model("weights/yolo_easb.onnx", shipped=True)   # raises ModelCardError listing every problem

Per task (``card["task"]``):

- ``segmentation``: input ``images`` (1, 3, H, W) at ``input_size``; outputs ``pred`` (1, N, 5|4 + nc + nm) with
  N = sum over ``strides`` of (H/s)(W/s) x anchors per cell, and ``proto`` (1, nm, H/4, W/4);
- ``super_resolution``: input ``card.input.name`` (1, c, h, w), output ``card.output.name`` (1, c, k h, k w);
- ``grasp``: input ``card.input`` (name and shape), outputs exactly ``card.outputs`` with their shapes.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from datasets.errors import DataError

TASKS = ("segmentation", "super_resolution", "grasp")
# what a shipped card must record besides the contract (make weights writes them: scripts/make_weights.py)
PROVENANCE_KEYS = ("recipe", "git_commit", "data_version", "data", "metrics", "test_metrics")


class ModelCardError(DataError):
    """An ONNX model and its card disagree (or the card lacks a field)."""


def _session(onnx_path: Path):
    import onnxruntime as ort

    opts = ort.SessionOptions()
    opts.intra_op_num_threads = 1
    opts.log_severity_level = 3
    return ort.InferenceSession(str(onnx_path), sess_options=opts, providers=["CPUExecutionProvider"])


def _check_segmentation(card: dict, sess, problems: list[str]) -> dict:
    ins = [i.name for i in sess.get_inputs()]
    if ins != ["images"]:
        problems.append(f"inputs {ins} != ['images']")
        return {}
    size = card.get("input_size")
    h, w = (int(size), int(size)) if isinstance(size, int) else (int(size[0]), int(size[1]))
    fixed = list(sess.get_inputs()[0].shape[1:])
    if all(isinstance(v, int) for v in fixed) and fixed != [3, h, w]:
        problems.append(f"input shape {fixed} != card input_size [3, {h}, {w}]")
        return {}
    nc, nm = len(card.get("classes") or []), int(card.get("nm", 32))
    strides = [int(s) for s in card.get("strides") or []]
    na = len(card["anchors"][0]) if card.get("anchors") else 1
    outs = dict(zip([o.name for o in sess.get_outputs()], sess.run(None, {"images": np.zeros((1, 3, h, w), np.float32)})))
    if set(outs) != {"pred", "proto"}:
        problems.append(f"outputs {sorted(outs)} != ['pred', 'proto']")
        return outs
    k = 5 if card.get("objectness", True) else 4
    n = sum((h // s) * (w // s) for s in strides) * na
    want_pred = (1, n, k + nc + nm)
    if tuple(outs["pred"].shape) != want_pred:
        problems.append(f"pred shape {tuple(outs['pred'].shape)} != {want_pred} (card: {nc} classes, nm {nm}, strides "
                        f"{strides}, {na} anchors per cell, objectness {k == 5})")  # fmt: skip
    if tuple(outs["proto"].shape) != (1, nm, h // 4, w // 4):
        problems.append(f"proto shape {tuple(outs['proto'].shape)} != {(1, nm, h // 4, w // 4)}")
    return outs


def _check_super_resolution(card: dict, sess, problems: list[str]) -> dict:
    inp, out = card.get("input") or {}, card.get("output") or {}
    k, c = int(card.get("scale", 0)), int((inp.get("shape") or [None, 0])[1] or 0)
    ins, outs_names = [i.name for i in sess.get_inputs()], [o.name for o in sess.get_outputs()]
    if ins != [inp.get("name")] or outs_names != [out.get("name")]:
        problems.append(f"inputs/outputs {ins}/{outs_names} != card {inp.get('name')!r}/{out.get('name')!r}")
        return {}
    if c not in (1, 3) or k < 2:
        problems.append(f"card input channels {c} / scale {k} are not a super-resolution model's")
        return {}
    res = sess.run(None, {ins[0]: np.zeros((1, c, 24, 32), np.float32)})[0]
    if tuple(res.shape) != (1, c, 24 * k, 32 * k):
        problems.append(f"output shape {tuple(res.shape)} for a (1, {c}, 24, 32) input != {(1, c, 24 * k, 32 * k)}")
    return {out["name"]: res}


def _check_grasp(card: dict, sess, problems: list[str]) -> dict:
    inp, want = card.get("input") or {}, card.get("outputs") or {}
    ins = sess.get_inputs()
    if [i.name for i in ins] != [inp.get("name")]:
        problems.append(f"inputs {[i.name for i in ins]} != card input {inp.get('name')!r}")
        return {}
    shape = [int(v) for v in inp.get("shape", [])]
    if list(ins[0].shape[1:]) != shape[1:]:
        problems.append(f"input shape {ins[0].shape} != card {shape}")
        return {}
    names = [o.name for o in sess.get_outputs()]
    if sorted(names) != sorted(want):
        problems.append(f"outputs {sorted(names)} != card outputs {sorted(want)}")
        return {}
    outs = dict(zip(names, sess.run(None, {inp["name"]: np.zeros([1, *shape[1:]], np.float32)})))
    for name, arr in outs.items():
        if list(arr.shape) != [int(v) for v in want[name]]:
            problems.append(f"output {name} shape {list(arr.shape)} != card {want[name]}")
    return outs


CHECKS = {"segmentation": _check_segmentation, "super_resolution": _check_super_resolution, "grasp": _check_grasp}


def check_model(onnx_path: str | Path, shipped: bool = False) -> dict:
    """Load ``onnx_path`` in onnxruntime and check it against the card beside it; return the card. Raises one
    ModelCardError listing every problem. ``shipped``: the card must also record ``PROVENANCE_KEYS``."""
    onnx_path = Path(onnx_path)
    card_path = onnx_path.with_suffix(".json")
    if not card_path.is_file():
        raise ModelCardError(f"{onnx_path}: no model card {card_path.name} beside it")
    try:
        card = json.loads(card_path.read_text())
    except (OSError, ValueError) as err:
        raise ModelCardError(f"{card_path}: not a readable JSON model card ({err})") from None
    if not isinstance(card, dict) or card.get("task") not in TASKS:
        raise ModelCardError(f"{card_path}: field 'task' must be one of {TASKS}, got {card.get('task')!r}")
    problems: list[str] = []
    try:
        sess = _session(onnx_path)
    except Exception as err:  # noqa: BLE001 - whatever onnxruntime raises for a damaged file
        raise ModelCardError(f"{onnx_path}: onnxruntime cannot load it ({type(err).__name__}: {err})") from None
    outs = CHECKS[card["task"]](card, sess, problems)
    bad = [n for n, a in outs.items() if not np.isfinite(np.asarray(a, np.float64)).all()]
    if bad:
        problems.append(f"outputs {bad} hold NaN/inf on a zero input")
    if shipped:
        missing = [k for k in PROVENANCE_KEYS if card.get(k) in (None, "", {}, [])]
        if missing:
            problems.append(f"card lacks {missing} (a shipped card records the recipe, data, commit and test metrics)")
    if problems:
        raise ModelCardError(f"{onnx_path} vs {card_path.name}: " + "; ".join(problems))
    return card
