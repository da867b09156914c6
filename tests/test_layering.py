"""The dependency direction of DESIGN.md: inference runs from exported models, never from training."""

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _imports(pkg: str) -> set[tuple[str, str]]:
    found = set()
    for path in (ROOT / pkg).rglob("*.py"):
        tree = ast.parse(path.read_text(), filename=str(path))
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                found |= {(str(path), a.name.split(".")[0]) for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                found.add((str(path), node.module.split(".")[0]))
    return found


def test_inference_never_imports_training():
    bad = [p for p, mod in _imports("inference") if mod == "training"]
    assert not bad, f"inference/ imports training/: {bad}"


def test_data_packages_do_not_import_training():
    for pkg in ("sim_datagen", "datasets"):
        bad = [p for p, mod in _imports(pkg) if mod in ("training", "inference", "evaluation")]
        assert not bad, f"{pkg}/ imports a downstream package: {bad}"


def test_every_package_has_a_docstring():
    for pkg in ("sim_datagen", "datasets", "training", "inference", "evaluation"):
        doc = ast.get_docstring(ast.parse((ROOT / pkg / "__init__.py").read_text()))
        assert doc and len(doc) > 80, pkg


def test_table2_scored_runs_are_tracked_and_their_checkpoints_are_not():
    """The seg_ablation study resumes on a fresh clone from the scored runs' eval.json kept in git (.gitignore);
    a run's metrics.csv and checkpoints stay out (an unfinished run's would be committed half-written)."""
    import shutil
    import subprocess

    import pytest

    if shutil.which("git") is None or not (ROOT / ".git").exists():
        pytest.skip("not a git checkout: .gitignore is not in effect")
    run = "reports/paper/seg_ablation/runs/yolov5_s0"

    def ignored(path: str) -> bool:
        return subprocess.run(["git", "check-ignore", "-q", path], cwd=ROOT).returncode == 0

    assert not ignored(f"{run}/eval.json")
    assert ignored(f"{run}/metrics.csv") and ignored(f"{run}/checkpoints/last.ckpt") and ignored(f"{run}/onnx/best.onnx") and ignored(f"{run}/run.rrd")
    assert ignored("reports/paper/picking/picking.md") and ignored("reports/quick/quick.md")
