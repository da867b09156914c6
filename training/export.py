"""``python -m training.export checkpoint=... out=models/ [name=...] [hparams.export_size=[480,640]]`` — ONNX + card.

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

        raise ConfigError(
            f"{checkpoint} was not written by a PharmaGrasp LightningModule (no 'pharmagrasp_class')"
        )
    mod_name, cls_name = cls_path.rsplit(".", 1)
    cls = getattr(importlib.import_module(mod_name), cls_name)
    module = cls.load_from_checkpoint(checkpoint, map_location="cpu", weights_only=False)
    module.eval()
    return module


def export(
    checkpoint: str | Path, out: str | Path = "models", name: str | None = None, hparams: dict | None = None
) -> Path:
    """Export ``checkpoint`` to ``out/<name>.onnx`` + ``out/<name>.json``; return the ONNX path.

    ``hparams`` overrides saved hyper-parameters before export, e.g. ``{"export_size": [480, 640]}``."""
    module = load_module(checkpoint)
    for key, value in (hparams or {}).items():
        if key not in module.hparams:
            from datasets.errors import ConfigError

            raise ConfigError(
                f"hparams.{key}: not a hyper-parameter of {type(module).__name__}; known: {sorted(module.hparams)}"
            )
        module.hparams[key] = value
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
        print(
            "usage: python -m training.export checkpoint=PATH [out=models/] [name=NAME] [hparams.KEY=YAML ...]",
            file=sys.stderr,
        )
        sys.exit(2)
    from datasets.errors import ConfigError, DataError

    try:
        import yaml

        overrides = {
            k.split(".", 1)[1]: yaml.safe_load(v) for k, v in args.items() if k.startswith("hparams.")
        }
        path = export(args["checkpoint"], args.get("out", "models"), args.get("name"), overrides)
    except (ConfigError, DataError) as err:
        print(f"error: {err}", file=sys.stderr)
        sys.exit(2)
    print(f"exported: {path} (+ {path.with_suffix('.json').name})")


if __name__ == "__main__":
    main(sys.argv[1:])
