"""Are the grasp labels that a denser relabel adds real grasps? Physical trials (the free gripper,
``inference.sim.grasp_trial``) of seeded samples of a split's symmetric positives: those the relabelled set adds
against those it shares with the original set.

    cp -al data/synth/v2 data/synth/v2n7
    python -m sim_datagen.relabel root=data/synth/v2n7 'splits=[val,test]' grasps.n_along=7
    python scripts/grasp_trial_labels.py data/synth/v2 data/synth/v2n7 600     # [split, default test]

Measured (stop 30, test split): added 578/600 = 96.3 %, shared 573/600 = 95.5 %.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from datasets.grasp_data import is_positive
from inference.grasp_pose import Grasp2D
from inference.sim.grasp_trial import run_trials


def positives(root_old: Path, root_new: Path, split: str) -> tuple[list, list]:
    """(shared, added): ``(scene_dir, group_id, Grasp2D)`` of the new set's symmetric positives, split by whether
    the old set has a candidate at the same centre."""
    shared, added = [], []
    for sid in (root_new / "splits" / f"{split}.txt").read_text().split():
        old = json.loads((root_old / sid / "meta.json").read_text())
        new = json.loads((root_new / sid / "meta.json").read_text())
        for io, inn in zip(old["instances"], new["instances"]):
            centres = {(round(g["center_px"][0]), round(g["center_px"][1])) for g in io["grasps"]}
            for g in inn["grasps"]:
                if not is_positive(g) or g["mode"] != "symmetric":
                    continue
                item = (str(root_new / sid), inn["group_id"],
                        Grasp2D(tuple(g["center_px"]), g["angle_rad"], g["width_px"], 1.0, g["jaw_size_px"]))  # fmt: skip
                key = (round(g["center_px"][0]), round(g["center_px"][1]))
                (shared if key in centres else added).append(item)
    return shared, added


def main(argv: list[str]) -> None:
    if len(argv) < 3:
        sys.exit(__doc__)
    root_old, root_new, n = Path(argv[0]), Path(argv[1]), int(argv[2])
    split = argv[3] if len(argv) > 3 else "test"
    shared, added = positives(root_old, root_new, split)
    print(f"{split}: symmetric positives shared {len(shared)}, added {len(added)}")
    rng = np.random.default_rng(0)
    for name, items in (("added", added), ("shared", shared)):
        pick = [items[i] for i in sorted(rng.choice(len(items), min(n, len(items)), replace=False))]
        res = run_trials(pick, workers=1, progress=True)
        ok = sum(r.success for r in res)
        why: dict[str, int] = {}
        for r in res:
            if not r.success:
                why[r.reason.split(":")[0]] = why.get(r.reason.split(":")[0], 0) + 1
        print(f"{name}: {ok}/{len(res)} = {ok / max(len(res), 1):.3f} hold; failures {why}", flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
