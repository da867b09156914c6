"""Oracle ceiling of the physical grasp trial: one meta.json ground-truth positive grasp (``on_top`` and
``collision_free``) of every on-top target of the test scenes, executed by the free gripper
(``inference.sim.grasp_trial``). Prints the success rate, per class, the failure reasons and the trial time;
writes one JSON line per trial (resumable: trials already in the file are not rerun).

``pick=centre``: the centre-most positive; ``pick=depth`` (default): the positives ranked by how deep the
fingers can go beside the target in the scene's depth image (``inference.grasp_pose.rank_by_jaw_depth``,
centre-most first among equals) -- the selection a real cell can make, no simulator state used.

    python scripts/grasp_trial_oracle.py data=data/synth/v2 split=test n_scenes=300 pick=depth out=outputs/grasp_oracle

Any ``TrialParams`` field may be set too (ablations), e.g. ``guarded=false fixed_insertion_m=0.015``.
"""

from __future__ import annotations

import json
import sys
from collections import Counter, defaultdict
from pathlib import Path

import numpy as np

from inference.grasp_pose import Grasp2D, rank_by_jaw_depth
from inference.sim.grasp_trial import TrialParams, first_positive, read_depth_m, run_trials, target_mask
from inference.sim.gripper import load_gripper_params


def _items(root: Path, split: str, n_scenes: int, pick: str):
    ids = (root / "splits" / f"{split}.txt").read_text().split()[:n_scenes]
    jaw = load_gripper_params().jaw_geometry()
    items, no_positive = [], 0
    for sid in ids:
        meta = json.loads((root / sid / "meta.json").read_text())
        depth = read_depth_m(root / sid) if pick == "depth" else None
        for inst in meta["instances"]:
            if not inst["on_top"]:
                continue
            gi = first_positive(inst)
            if gi is None:
                no_positive += 1
                continue
            if pick == "depth":
                pos = [i for i, g in enumerate(inst["grasps"]) if g["on_top"] and g["collision_free"]]
                pos.sort(key=lambda i: abs(i - gi))  # centre-most first
                cands = [Grasp2D.from_meta(inst["grasps"][i]) for i in pos]
                K, T = meta["camera"]["K"], meta["camera"]["T_world_cam"]
                mask = target_mask(root / sid, inst["group_id"], depth.shape)
                ranked = rank_by_jaw_depth(cands, depth, K, T, mask=mask, jaw=jaw)
                if ranked:
                    gi = pos[ranked[0][0]]
            items.append((root / sid, inst["group_id"], Grasp2D.from_meta(inst["grasps"][gi])))
    return ids, items, no_positive


def main(argv: list[str]) -> int:
    args = dict(a.split("=", 1) for a in argv)
    root = Path(args.get("data", "data/synth/v2"))
    split = args.get("split", "test")
    n_scenes = int(args.get("n_scenes", 300))
    pick = args.get("pick", "depth")
    if pick not in ("centre", "depth"):
        raise SystemExit(f"pick={pick!r}: use pick=centre or pick=depth")
    out = Path(args.get("out", "outputs/grasp_oracle"))
    fields = TrialParams.__dataclass_fields__
    unknown = set(args) - {"data", "split", "n_scenes", "pick", "out"} - set(fields)
    if unknown:
        raise SystemExit(f"unknown key(s) {sorted(unknown)}; TrialParams fields: {sorted(fields)}")
    kw, defaults = {}, TrialParams()
    for k in set(args) & set(fields):
        v, d = args[k], getattr(defaults, k)
        kind = float if d is None else type(d)
        kw[k] = None if v == "null" else (v.lower() == "true") if kind is bool else kind(v)
    params = TrialParams(**kw)
    out.mkdir(parents=True, exist_ok=True)
    log = out / "trials.jsonl"
    ids, items, no_positive = _items(root, split, n_scenes, pick)
    done = {}
    if log.is_file():
        for line in log.read_text().splitlines():
            r = json.loads(line)
            done[(Path(r["scene_dir"]).name, r["group_id"])] = r
    todo = [it for it in items if (it[0].name, it[1]) not in done]
    print(
        f"{len(ids)} scenes, {len(items)} on-top targets with a positive grasp "
        f"({no_positive} on-top targets without one), {len(todo)} to run"
    )
    with open(log, "a") as fh:
        for i in range(0, len(todo), 50):
            for r in run_trials(todo[i : i + 50], workers=1, progress=True, params=params):
                d = r.to_dict()
                fh.write(json.dumps(d) + "\n")
                done[(Path(d["scene_dir"]).name, d["group_id"])] = d
            fh.flush()
    rows = [done[(it[0].name, it[1])] for it in items]
    n = len(rows)
    ok = sum(r["success"] for r in rows)
    print(f"\noracle physical success: {ok}/{n} = {100 * ok / max(n, 1):.2f} %")
    per = defaultdict(lambda: [0, 0])
    for r in rows:
        per[r["target_class"]][0] += r["success"]
        per[r["target_class"]][1] += 1
    print(
        "per class: " + ", ".join(f"{c} {s}/{t} ({100 * s / t:.1f} %)" for c, (s, t) in sorted(per.items()))
    )
    reasons = Counter(r["reason"].split(":")[0] for r in rows if not r["success"])
    print("failure reasons: " + (", ".join(f"{k}: {v}" for k, v in reasons.most_common()) or "none"))
    wall = np.array([r["wall_s"] for r in rows])
    sim = np.array([r["sim_s"] for r in rows])
    drift = np.array([r["max_drift_m"] for r in rows])
    slip = np.array([r["slip_m"] for r in rows if r["success"]])
    print(
        f"trial wall time: median {np.median(wall):.3f} s, p95 {np.percentile(wall, 95):.3f} s; "
        f"simulated {np.median(sim):.2f} s per trial (x{np.sum(sim) / np.sum(wall):.1f} real time)"
    )
    print(
        f"rebuilt-scene drift after settling: median {1000 * np.median(drift):.3f} mm, "
        f"max {1000 * drift.max():.3f} mm; slip of held targets: median {1000 * np.median(slip):.3f} mm, "
        f"max {1000 * slip.max():.3f} mm"
    )
    for r in rows:
        if not r["success"]:
            print(f"  FAIL {Path(r['scene_dir']).name} g{r['group_id']} {r['target_class']}: {r['reason']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
