"""Where an exported model came from, for its model card (``training.export``): the training command (the Hydra run
folder's ``.hydra/overrides.yaml``), the test metrics of that run (``metrics.csv``, ``test/*``: the pass
``training.train`` runs on the best checkpoint after fit) and the git commit of the code."""

from __future__ import annotations

import csv
import math
import shlex
import subprocess
from pathlib import Path

import yaml

REPO = Path(__file__).resolve().parents[1]


def git_commit(repo: Path = REPO) -> dict:
    """``{"git_commit": sha, "git_dirty": bool}`` of ``repo`` (tracked files changed = dirty); {} outside git."""
    try:
        sha = subprocess.run(["git", "rev-parse", "HEAD"], cwd=repo, capture_output=True, text=True, timeout=10)
        if sha.returncode != 0:
            return {}
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"], cwd=repo, capture_output=True, text=True,
            timeout=20,
        )  # fmt: skip
    except (OSError, subprocess.SubprocessError):
        return {}
    return {"git_commit": sha.stdout.strip(), "git_dirty": bool(dirty.stdout.strip())}


def run_dir_of(checkpoint: str | Path) -> Path | None:
    """The Hydra run folder of ``<run>/checkpoints/<name>.ckpt``, or None for a checkpoint elsewhere."""
    p = Path(checkpoint).resolve()
    return p.parent.parent if p.parent.name == "checkpoints" else None


def recipe_command(run_dir: Path) -> str | None:
    """``python -m training <overrides>`` of the run, from ``.hydra/overrides.yaml``."""
    f = Path(run_dir) / ".hydra" / "overrides.yaml"
    if not f.is_file():
        return None
    try:
        overrides = yaml.safe_load(f.read_text()) or []
    except yaml.YAMLError:
        return None
    kept = [str(o) for o in overrides if not str(o).startswith("ckpt_path=")]  # a resume is not part of the recipe
    return "python -m training " + " ".join(shlex.quote(o) for o in kept)


def read_test_metrics(run_dir: Path) -> dict[str, float]:
    """The last logged value of every ``test/*`` column of the run's ``metrics.csv``."""
    f = Path(run_dir) / "metrics.csv"
    out: dict[str, float] = {}
    if not f.is_file():
        return out
    with open(f, newline="") as fh:
        for row in csv.DictReader(fh):
            for k, v in row.items():
                if k and k.startswith("test/") and v not in (None, ""):
                    try:
                        x = float(v)
                    except ValueError:
                        continue
                    if math.isfinite(x):
                        out[k] = round(x, 5)
    return out


def provenance(checkpoint: str | Path) -> dict:
    """Card fields: git commit (at export), and for a checkpoint inside a Hydra run: recipe, test metrics, run."""
    out = git_commit()
    run = run_dir_of(checkpoint)
    if run is not None:
        recipe = recipe_command(run)
        if recipe:
            out["recipe"] = recipe
        metrics = read_test_metrics(run)
        if metrics:
            out["test_metrics"] = metrics
        out["run_dir"] = repo_relative(run)
    return out


def repo_relative(path: Path, repo: Path = REPO) -> str:
    """``path`` relative to the repository root when it lies inside it (a card stays true in any clone)."""
    try:
        return Path(path).resolve().relative_to(repo.resolve()).as_posix()
    except ValueError:
        return str(path)
