"""Every module that imports mujoco has the offscreen backend set before mujoco loads (``sim_datagen.gl``, directly
or through an earlier import): MuJoCo picks its GL backend when it is imported, and one picked without
``MUJOCO_GL=egl`` needs a display this machine lacks (``python -m sim_datagen.relabel`` once failed that way)."""

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("sim_datagen", "inference", "evaluation", "datasets", "training")

# records MUJOCO_GL at the moment mujoco is first imported, then imports the module under test
PROBE = """
import importlib.abc, os, sys
seen = []
class Watch(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path, target=None):
        if name == "mujoco" and not seen:
            seen.append(os.environ.get("MUJOCO_GL"))
        return None
sys.meta_path.insert(0, Watch())
import {module}
print("MUJOCO_GL at import:", seen[0] if seen else "mujoco not imported")
"""


def modules_importing_mujoco() -> list[str]:
    out = []
    for pkg in PACKAGES:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            if any(re.match(r"(import mujoco\b|from mujoco\b)", ln) for ln in path.read_text().splitlines()):
                rel = path.relative_to(ROOT).with_suffix("")
                out.append(".".join(rel.parts[:-1] if rel.name == "__init__" else rel.parts))
    return out


@pytest.mark.parametrize("module", modules_importing_mujoco())
def test_mujoco_loads_with_the_offscreen_backend(module):
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}
    out = subprocess.run([sys.executable, "-c", PROBE.format(module=module)], cwd=ROOT, env=env,
                         capture_output=True, text=True, check=True)  # fmt: skip
    assert out.stdout.strip().endswith("egl"), f"{module}: {out.stdout.strip()}"
