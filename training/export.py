"""``python -m training.export checkpoint=... out=models/ [name=...]`` — ONNX + JSON model card.

The checkpoint records its LightningModule class (``training.base.ExportableModule``); that class
exports its own network (``export_onnx``) and returns the card: classes, input size, normalisation,
anchors/strides where relevant, metrics, data version.
"""

from __future__ import annotations

import importlib
import json
import os
import sys
from pathlib import Path

import torch


def load_module(checkpoint: str | Path):
    """Rebuild the LightningModule stored in ``checkpoint`` (eval mode, CPU, EMA weights if it has them)."""
    checkpoint = Path(checkpoint)
    if not checkpoint.exists():
        from datasets.errors import ConfigError

        raise ConfigError(f"checkpoint={checkpoint} does not exist")
    ckpt = torch.load(checkpoint, map_location="cpu", weights_only=False)
    cls_path = ckpt.get("pharmagrasp_class")
    if not cls_path:
        from datasets.errors import ConfigError

        raise ConfigError(f"{checkpoint} was not written by a PharmaGrasp LightningModule (no 'pharmagrasp_class')")
    mod_name, cls_name = cls_path.rsplit(".", 1)
    cls = getattr(importlib.import_module(mod_name), cls_name)
    module = cls.load_from_checkpoint(checkpoint, map_location="cpu", weights_only=False)
    module.eval()
    return module


def export(checkpoint: str | Path, out: str | Path = "models", name: str | None = None) -> Path:
    """Export ``checkpoint`` to ``out/<name>.onnx`` + ``out/<name>.json``; return the ONNX path."""
    module = load_module(checkpoint)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    name = name or getattr(module, "export_name", type(module).__name__.lower())
    card = module.export_onnx(out, name)
    card.setdefault("checkpoint", str(checkpoint))
    tmp = out / f".{name}.json.tmp"
    tmp.write_text(json.dumps(card, indent=2))
    os.replace(tmp, out / f"{name}.json")
    return out / f"{name}.onnx"


def main(argv: list[str]) -> None:
    args = dict(a.split("=", 1) for a in argv if "=" in a)
    if "checkpoint" not in args:
        print("usage: python -m training.export checkpoint=PATH [out=models/] [name=NAME]", file=sys.stderr)
        sys.exit(2)
    from datasets.errors import ConfigError, DataError

    try:
        path = export(args["checkpoint"], args.get("out", "models"), args.get("name"))
    except (ConfigError, DataError) as err:
        print(f"error: {err}", file=sys.stderr)
        sys.exit(2)
    print(f"exported: {path} (+ {path.with_suffix('.json').name})")


if __name__ == "__main__":
    main(sys.argv[1:])
