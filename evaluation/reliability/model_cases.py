"""Generated corrupt model files: model cards + ONNX (through ``inference.Segmenter`` / ``SuperResolver``) and
checkpoints (through ``python -m training.export``'s ``main`` and the segmentation report's checkpoint reader).

The valid bases are tiny untrained models built here and exported with ``training.export`` into the work
folder: a YOLO-EASB-n segmenter (64x64 input) and an improved SRCNN (x2), each with checkpoint, ONNX and card.
"""

from __future__ import annotations

import json
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np


@dataclass
class Models:
    seg_ckpt: Path
    sr_ckpt: Path
    seg_onnx: Path
    sr_onnx: Path


def build_models(folder: Path) -> Models:
    """Tiny untrained checkpoints of both model kinds, exported by ``training.export.export``."""
    import lightning as L
    import torch
    from omegaconf import OmegaConf

    from training.export import export
    from training.segmentation import SegmentationModule
    from training.super_resolution import SuperResolutionModule

    folder.mkdir(parents=True, exist_ok=True)
    torch.manual_seed(0)

    def save(module, path: Path) -> Path:
        module.on_save_checkpoint(state := {})
        state.update(
            state_dict=module.state_dict(),
            hyper_parameters=dict(module.hparams),
            **{"pytorch-lightning_version": L.__version__},
        )
        torch.save(state, path)
        return path

    seg = SegmentationModule(net={"scale": "n"}, imgsz=64, export_size=[64, 64])
    sr = SuperResolutionModule(
        OmegaConf.create({"_target_": "training.models.srcnn.ImprovedSRCNN", "d": 16, "s": 8, "m": 1}),
        scale=2,
        channels="rgb",
        export_name="srcnn",
    )
    seg_ckpt, sr_ckpt = save(seg, folder / "seg.ckpt"), save(sr, folder / "sr.ckpt")
    return Models(seg_ckpt, sr_ckpt, export(seg_ckpt, folder / "models", "seg"), export(sr_ckpt, folder / "models", "sr"))


@dataclass
class FileCase:
    name: str
    path: Path  # the file handed to the reader
    expect: str = "reject"
    names: tuple[str, ...] = ()  # what a clear message must name (default: path.name)


def card_cases(models: Models, folder: Path) -> tuple[list[FileCase], list[FileCase]]:
    """(Segmenter cases, SuperResolver cases): each case is an .onnx + .json pair in its own subfolder."""
    seg_card = json.loads(models.seg_onnx.with_suffix(".json").read_text())
    sr_card = json.loads(models.sr_onnx.with_suffix(".json").read_text())
    seg_bytes, sr_bytes = models.seg_onnx.read_bytes(), models.sr_onnx.read_bytes()

    def pair(kind: str, name: str, card, onnx: bytes | None, expect="reject", card_is_text=False) -> FileCase:
        d = folder / kind / name
        d.mkdir(parents=True)
        stem = d / "model"
        if card is not None:
            text = card if card_is_text else json.dumps(card, allow_nan=True)
            (stem.with_suffix(".json").write_bytes if isinstance(text, bytes) else stem.with_suffix(".json").write_text)(text)
        if onnx is not None:
            stem.with_suffix(".onnx").write_bytes(onnx)
        names = (name,)  # the folder name is in every path the reader can mention
        return FileCase(name, stem.with_suffix(".onnx"), expect, names)

    def edits(card: dict, **kw) -> dict:
        c = dict(card)
        for k, v in kw.items():
            if v is None:
                c.pop(k, None)
            else:
                c[k] = v
        return c

    common = [
        ("card_missing", None, "ONNX"),
        ("card_empty", "", "ONNX"),
        ("card_truncated", "TRUNC", "ONNX"),
        ("card_nested_bomb", "[" * 100_000 + "]" * 100_000, "ONNX"),
        ("card_top_level_list", "[1, 2]", "ONNX"),
        ("card_null", "null", "ONNX"),
        ("card_utf16", "UTF16", "ONNX"),
        ("card_bom", "BOM", "ONNX"),
        ("card_is_folder", "DIR", "ONNX"),
        ("onnx_missing", "CARD", None),
        ("onnx_empty", "CARD", b""),
        ("onnx_truncated", "CARD", "HALF"),
        ("onnx_first_100_bytes", "CARD", "HEAD"),
        ("onnx_random_bytes", "CARD", np.random.default_rng(0).bytes(4096)),
        ("onnx_is_the_card_text", "CARD", "CARDTEXT"),
        ("onnx_of_the_other_model", "CARD", "OTHER"),
        ("card_of_the_other_model", "OTHERCARD", "ONNX"),
    ]
    out = {}
    for kind, card, onnx_b, other_card, other_b in (
        ("seg", seg_card, seg_bytes, sr_card, sr_bytes),
        ("sr", sr_card, sr_bytes, seg_card, seg_bytes),
    ):
        cases = []
        good_text = json.dumps(card)
        for name, c, o in common:
            ob = {"ONNX": onnx_b, "HALF": onnx_b[: len(onnx_b) // 2], "HEAD": onnx_b[:100], "OTHER": other_b,
                  "CARDTEXT": good_text.encode()}.get(o, o) if isinstance(o, str) else o
            text = True
            if c == "CARD":
                cv = good_text
            elif c == "OTHERCARD":
                cv = json.dumps(other_card)
            elif c == "TRUNC":
                cv = good_text[: len(good_text) // 2]
            elif c == "UTF16":
                cv = good_text.encode("utf-16")
            elif c == "BOM":
                cv = b"\xef\xbb\xbf" + good_text.encode()
            else:
                cv = c
            if c == "DIR":
                fc = pair(kind, name, None, ob)
                fc.path.with_suffix(".json").mkdir()
            else:
                fc = pair(kind, name, cv, ob, card_is_text=text)
            if name == "card_bom":
                fc.expect = "any"
            cases.append(fc)
        out[kind] = cases
    seg, sr = out["seg"], out["sr"]
    for name, card in [
        ("classes_empty", edits(seg_card, classes=[])),
        ("classes_string", edits(seg_card, classes="Amo")),
        ("classes_missing", edits(seg_card, classes=None)),
        ("classes_three_for_ten", edits(seg_card, classes=["a", "b", "c"])),
        ("input_size_string", edits(seg_card, input_size="64")),
        ("input_size_one_value", edits(seg_card, input_size=[64])),
        ("input_size_wrong", edits(seg_card, input_size=[96, 96])),
        ("input_size_negative", edits(seg_card, input_size=[-64, 64])),
        ("nm_string", edits(seg_card, nm="thirty-two")),
        ("nm_wrong", edits(seg_card, nm=16)),
        ("strides_strings", edits(seg_card, strides=["a", "b"])),
        ("normalisation_nan", edits(seg_card, normalisation={"mean": [float("nan")] * 3, "std": [1, 1, 1]})),
        ("normalisation_two_values", edits(seg_card, normalisation={"mean": [0, 0], "std": [1, 1]})),
        ("normalisation_std_zero", edits(seg_card, normalisation={"mean": [0, 0, 0], "std": [0, 0, 0]})),
        ("onnx_field_moved", edits(seg_card, onnx="/nonexistent/model.onnx")),  # found beside the card: loads
        ("onnx_field_nonexistent", edits(seg_card, onnx="/nonexistent/other.onnx")),
    ]:
        seg.append(pair("seg", name, card, seg_bytes))
        if name.startswith("onnx_field"):  # the 'onnx' field is read when the card is the file given
            seg[-1].path = seg[-1].path.with_suffix(".json")
            seg[-1].expect = "accept" if name == "onnx_field_moved" else "reject"
    for name, card in [
        ("task_missing", edits(sr_card, task=None)),
        ("scale_missing", edits(sr_card, scale=None)),
        ("scale_string", edits(sr_card, scale="two")),
        ("scale_zero", edits(sr_card, scale=0)),
        ("scale_wrong", edits(sr_card, scale=3)),
        ("channels_unknown", edits(sr_card, channels="bgr")),
        ("channels_missing", edits(sr_card, channels=None)),
        ("channels_y_for_rgb_model", edits(sr_card, channels="y")),
        ("y_weights_two", edits(sr_card, y_weights=[0.5, 0.5])),
        ("residual_string", edits(sr_card, residual="no")),
        ("card_top_level_string", '"super_resolution"'),
        ("scale_nan", edits(sr_card, scale=float("nan"))),
        ("scale_1e400_int", None),
        ("channels_number", edits(sr_card, channels=3)),
        ("card_missing_fields_all", {"task": "super_resolution"}),
    ]:
        if name == "scale_1e400_int":
            sr.append(pair("sr", name, good_text_sr(sr_card), sr_bytes, card_is_text=True))
        elif isinstance(card, str):
            sr.append(pair("sr", name, card, sr_bytes, card_is_text=True))
        else:
            sr.append(pair("sr", name, card, sr_bytes))
    return seg, sr


def good_text_sr(sr_card: dict) -> str:
    return json.dumps(sr_card).replace('"scale": 2', '"scale": 1' + "0" * 400)


def checkpoint_cases(models: Models, folder: Path) -> list[FileCase]:
    """Corrupt checkpoints and another model's checkpoint."""
    import torch

    folder.mkdir(parents=True, exist_ok=True)
    seg_b = models.seg_ckpt.read_bytes()
    cases: list[FileCase] = []

    def raw(name: str, data: bytes, expect="reject") -> None:
        p = folder / f"{name}.ckpt"
        p.write_bytes(data)
        cases.append(FileCase(name, p, expect))

    def saved(name: str, obj, expect="reject") -> None:
        p = folder / f"{name}.ckpt"
        torch.save(obj, p)
        cases.append(FileCase(name, p, expect))

    raw("truncated_half", seg_b[: len(seg_b) // 2])
    raw("truncated_to_100_bytes", seg_b[:100])
    raw("last_byte_cut", seg_b[:-1])
    raw("empty", b"")
    raw("random_bytes", np.random.default_rng(1).bytes(10_000))
    raw("text_file", b"this is not a checkpoint\n")
    raw("onnx_renamed", models.seg_onnx.read_bytes())
    raw("card_renamed", models.seg_onnx.with_suffix(".json").read_bytes())
    zp = folder / "zip_not_torch.ckpt"
    with zipfile.ZipFile(zp, "w") as z:
        z.writestr("hello.txt", "not a torch archive")
    cases.append(FileCase("zip_not_torch", zp))
    (folder / "folder.ckpt").mkdir()
    cases.append(FileCase("folder_named_ckpt", folder / "folder.ckpt"))
    cases.append(FileCase("missing", folder / "missing.ckpt"))
    good = torch.load(models.seg_ckpt, map_location="cpu", weights_only=False)
    sr_good = torch.load(models.sr_ckpt, map_location="cpu", weights_only=False)
    saved("a_list", [1, 2, 3])
    saved("no_pharmagrasp_class", {k: v for k, v in good.items() if k != "pharmagrasp_class"})
    saved("class_is_os_system", dict(good, pharmagrasp_class="os.system"))
    saved("class_module_missing", dict(good, pharmagrasp_class="training.nonexistent.Module"))
    saved("class_not_a_module_class", dict(good, pharmagrasp_class="builtins.dict"))
    saved("class_number", dict(good, pharmagrasp_class=42))
    saved("seg_class_with_sr_weights", dict(sr_good, pharmagrasp_class=good["pharmagrasp_class"]))
    saved("sr_class_with_seg_weights", dict(good, pharmagrasp_class=sr_good["pharmagrasp_class"]))
    saved("state_dict_missing", {k: v for k, v in good.items() if k != "state_dict"})
    saved("hyper_parameters_missing", {k: v for k, v in good.items() if k != "hyper_parameters"})
    saved("weights_nan", dict(good, state_dict={k: v.float().fill_(float("nan")) if v.is_floating_point() else v
                                                 for k, v in good["state_dict"].items()}))
    saved("one_tensor_wrong_shape", dict(good, state_dict={
        k: (v[:1] if i == 0 else v) for i, (k, v) in enumerate(good["state_dict"].items())}))
    return cases
