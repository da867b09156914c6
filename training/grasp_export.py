"""ONNX export + model card of a grasp network (``training.grasp.GraspModule``), called by ``python -m
training.export checkpoint=... out=models/`` through ``GraspModule.export_onnx``.

The card says everything ``inference.grasp_detector.GraspDetector`` needs to build the input and decode the
output without ``training``: input form (crop | scene), size, fill value, channels, normalisation, output names and
shapes, angle bins and the stride of the angle map, width scale, decoding parameters, metrics and data version.
"""

from __future__ import annotations

import contextlib
import copy
import io
import os
from pathlib import Path

import torch

CARD_VERSION = 1


def export_grasp_onnx(module, out_dir: Path, name: str) -> dict:
    from training.grasp import AGA_OUTPUTS, GRCONV_OUTPUTS, _Deploy

    out_dir.mkdir(parents=True, exist_ok=True)
    hp = module.hparams
    net = copy.deepcopy(module.net).cpu().eval()
    s, c = int(hp.size), module.in_ch
    names = list(GRCONV_OUTPUTS if module.kind == "grconv" else AGA_OUTPUTS)
    tmp = out_dir / f".{name}.onnx.tmp"
    with contextlib.redirect_stdout(io.StringIO()), torch.no_grad():
        torch.onnx.export(
            _Deploy(net), (torch.zeros(1, c, s, s),), str(tmp), opset_version=17, dynamo=False,
            input_names=["image"], output_names=names,
            dynamic_axes={"image": {0: "batch"}, **{n: {0: "batch"} for n in names}},
        )  # fmt: skip
    os.replace(tmp, out_dir / f"{name}.onnx")
    if module.kind == "grconv":
        outputs = {n: [1, 1, s, s] for n in names}
        extra = {"width_scale": float(hp.decode.get("width_scale", 150.0)), "angle": "theta = atan2(sin, cos) / 2"}
    else:
        bins = int(net.angle_bins)
        outputs = {"confidence": [1, 1, s, s], "angle": [1, bins, s // 2, s // 2], "width": [1, 1, s, s]}
        extra = {
            "angle_bins": bins,
            "angle_bin_deg": 360.0 / bins,
            "angle_map": "logits at stride 2 over [0, 2 pi); bilinear at the peak + argmax = the full-res argmax",
            "angle_stride": 2,
            "width_scale": float(hp.decode.get("width_scale", 200.0)),
        }
    return {
        "task": "grasp",
        "card_version": CARD_VERSION,
        "onnx": f"{name}.onnx",
        "architecture": type(net).__name__,
        "decode_kind": module.kind,
        "net": dict(hp.net),
        "loss": dict(hp.loss) if module.kind == "aga" else {"kind": "smooth_l1"},
        "input": {
            "name": "image",
            "shape": [1, c, s, s],
            "dtype": "float32",
            "form": hp.form,
            "form_note": "crop: isolate_target (the target's mask box centred in a size x size crop, everything "
            "outside the mask = fill; with context_px > 0 only the pixels beyond the mask box grown by context_px, "
            "and the target mask is the last channel); scene: letterbox_scene (longer side = size, padded with fill)",
            "size": s,
            "fill": int(hp.fill),
            "context_px": int(hp.get("context_px", 0)),
            "channels": ("rgbd" if hp.depth else "rgb") + ("+mask" if hp.get("context_px", 0) else ""),
        },
        "normalisation": "rgb / 255, minus the mean of the whole input image (one scalar); depth channel: metres "
        "minus the median valid depth, clipped to +-0.1 m, / 0.1, invalid = 0 (datasets.grasp_crop.network_input)",
        "outputs": outputs,
        **extra,
        "decode": dict(hp.decode),
        "angle_convention": "jaw-closing line in the image, atan2(dv, du) mod pi (sim_datagen.grasps)",
        "metrics": dict(module.best_metrics),
        "metrics_note": "Cornell rectangle metric of the top-1 grasp (angle <= 30 deg mod pi, IoU > 0.25) on the "
        "validation targets with a positive grasp, best validation",
        "data_version": module.data_version,
        "parameters": int(sum(p.numel() for p in net.parameters())),
    }
