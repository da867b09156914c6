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


def read_checkpoint(checkpoint: str | Path) -> dict:
    """``torch.load`` of a PharmaGrasp checkpoint; a missing, truncated or foreign file is one ConfigError naming
    it. (torch raises RuntimeError, EOFError, UnpicklingError, ... for a damaged file.)"""
    from datasets.errors import ConfigError

    checkpoint = Path(checkpoint)
    if not checkpoint.is_file():
        what = "is a folder, not a checkpoint file" if checkpoint.is_dir() else "does not exist"
        raise ConfigError(f"checkpoint={checkpoint} {what}")
    try:
        ckpt = torch.load(checkpoint, map_location="cpu", weights_only=False)
    except Exception as e:  # noqa: BLE001 - whatever a damaged archive raises
        raise ConfigError(
            f"checkpoint={checkpoint} is not a readable torch checkpoint ({type(e).__name__}: "
            f"{str(e).splitlines()[0][:160] if str(e) else ''}); it may be truncated: use another one, e.g. last.ckpt"
        ) from None
    if not isinstance(ckpt, dict) or not isinstance(ckpt.get("state_dict"), dict):
        raise ConfigError(f"checkpoint={checkpoint} holds no Lightning 'state_dict'; is it a training checkpoint?")
    return ckpt


def checkpoint_class(checkpoint: Path, ckpt: dict) -> type:
    """The ExportableModule subclass named by the checkpoint's ``pharmagrasp_class``."""
    from datasets.errors import ConfigError
    from training.base import ExportableModule

    cls_path = ckpt.get("pharmagrasp_class")
    if not cls_path:
        raise ConfigError(
            f"{checkpoint} was not written by a PharmaGrasp LightningModule (no 'pharmagrasp_class')"
        )
    cls = None
    if isinstance(cls_path, str) and cls_path.startswith("training.") and "." in cls_path:
        mod_name, cls_name = cls_path.rsplit(".", 1)
        try:
            cls = getattr(importlib.import_module(mod_name), cls_name, None)
        except ImportError:
            cls = None
    if not (isinstance(cls, type) and issubclass(cls, ExportableModule)):
        raise ConfigError(
            f"{checkpoint}: pharmagrasp_class {cls_path!r} is not a PharmaGrasp training module "
            "(training.*.ExportableModule subclass); the checkpoint is damaged or from another project"
        )
    return cls


def load_module(checkpoint: str | Path):
    """Rebuild the LightningModule stored in ``checkpoint`` (eval mode, CPU, EMA weights if it has them)."""
    from datasets.errors import ConfigError

    checkpoint = Path(checkpoint)
    ckpt = read_checkpoint(checkpoint)
    cls = checkpoint_class(checkpoint, ckpt)
    if not isinstance(ckpt.get("hyper_parameters"), dict):
        raise ConfigError(f"{checkpoint} has no hyper_parameters; it cannot say which {cls.__name__} it holds")
    bad = [k for k, v in ckpt["state_dict"].items() if torch.is_tensor(v) and v.is_floating_point()
           and not bool(torch.isfinite(v).all())]
    if bad:
        raise ConfigError(
            f"{checkpoint}: {len(bad)} weight tensors hold NaN/inf (e.g. {bad[0]}); the run diverged: "
            "use an earlier checkpoint"
        )
    try:
        module = cls.load_from_checkpoint(checkpoint, map_location="cpu", weights_only=False)
    except Exception as e:  # noqa: BLE001 - weights of another architecture, bad hyper-parameters, ...
        raise ConfigError(
            f"{checkpoint}: cannot rebuild its {cls.__name__} ({type(e).__name__}: {str(e).splitlines()[0][:200]}); "
            "the weights belong to another model or the checkpoint is damaged"
        ) from None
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
    from training.provenance import provenance

    for key, value in provenance(checkpoint).items():  # git commit; recipe command + test metrics of its run
        card.setdefault(key, value)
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
