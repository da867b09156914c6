"""Where the runtime models come from: the user's exported ``models/``, else the shipped ``weights/``.

Resolution order (``python -m inference``, ``make demo``, every caller of ``resolve_models_dir``):

1. an explicit folder (``pipeline.models.dir=...``), used as given;
2. ``models/`` (relative to the current directory; ``python -m training.export ... out=models/`` writes there)
   when it holds every card the pipeline needs;
3. ``weights/`` of the repository (the shipped default models, ``make weights``) when it holds them;
4. otherwise ``models/``, so the pipeline's missing-card error names the folder a user exports to.

``python -m inference.model_dir [segmenter,grasp,sr]`` prints the folder for the Makefile and exits 1 when neither
folder holds those cards. Torch-free (reads file names only).
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path

USER_DIR = Path("models")
SHIPPED_DIR = Path(__file__).resolve().parents[1] / "weights"
DEFAULT_CARDS = {"segmenter": "yolo_easb.json", "grasp": "iaffga.json", "sr": "srcnn.json"}


@dataclass(frozen=True)
class ModelsDir:
    path: Path
    source: str  # "given" | "models" | "weights" | "none"
    found: bool  # the folder holds every needed card

    def describe(self) -> str:
        what = {
            "given": "pipeline.models.dir, as given",
            "models": "your exported models (models/ holds every card)",
            "weights": "the shipped default weights (models/ does not hold every card)",
            "none": "neither models/ nor weights/ holds every card",
        }[self.source]
        return f"{self.path} ({what})"


def _card_name(name: str) -> str:
    p = Path(str(name))
    return str(p if p.suffix == ".json" else p.with_suffix(".json"))


def required_cards(pipeline_cfg: dict) -> list[str]:
    """The card files a pipeline config (``conf/pipeline/*.yaml`` node) needs: the segmenter when segmentation is
    on, the grasp net, the SR model when SR is on. Absolute paths are left out (they name no folder)."""
    models = dict(pipeline_cfg.get("models") or {})
    stages = dict(pipeline_cfg.get("stages") or {})
    where = (stages.get("sr") or {}).get("where", "off")
    needed = [("grasp", True), ("segmenter", bool(stages.get("segmentation", True)))]
    needed.append(("sr", where not in (False, None, "off")))
    out = []
    for role, need in needed:
        name = models.get(role, DEFAULT_CARDS[role])
        if need and name and not Path(str(name)).is_absolute():
            out.append(_card_name(name))
    return out


def holds(folder: Path, cards: list[str]) -> bool:
    return all((Path(folder) / c).is_file() for c in cards)


def resolve_models_dir(
    explicit: str | Path | None,
    cards: list[str],
    user_dir: str | Path = USER_DIR,
    shipped_dir: str | Path = SHIPPED_DIR,
) -> ModelsDir:
    """The folder the models are loaded from (see the module docstring for the order)."""
    if explicit not in (None, ""):
        path = Path(str(explicit))
        return ModelsDir(path, "given", holds(path, cards))
    user_dir, shipped_dir = Path(user_dir), Path(shipped_dir)
    if holds(user_dir, cards):
        return ModelsDir(user_dir, "models", True)
    if holds(shipped_dir, cards):
        return ModelsDir(shipped_dir, "weights", True)
    return ModelsDir(user_dir, "none", False)


def main(argv: list[str]) -> int:
    roles = (argv[0].split(",") if argv else ["segmenter", "grasp"])
    bad = [r for r in roles if r not in DEFAULT_CARDS]
    if bad:
        print(f"usage: python -m inference.model_dir [{','.join(DEFAULT_CARDS)}]; unknown: {bad}", file=sys.stderr)
        return 2
    found = resolve_models_dir(None, [DEFAULT_CARDS[r] for r in roles])
    print(found.path)
    return 0 if found.found else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
