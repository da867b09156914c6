"""How well the grasp score (inference.selection) ranks drugs: against the simulator's completeness and on_top.

On the scenes of a split (ground-truth visible masks from the LabelMe polygons, the noisy depth.png, rgb.png):
- Spearman rank correlation between the score and meta.json ``completeness``, per scene (>= 3 drugs), mean;
- how often the top pick is ``on_top`` (against the share of on-top drugs: a random pick's rate);
- the same for mask area alone (the naive baseline).

    python scripts/bench_selection.py --root data/synth/v2 --split test
    python scripts/bench_selection.py --split val --grid      # small weight grid (choose weights on val)
"""

from __future__ import annotations

import argparse
import itertools
import json
import sys
from pathlib import Path

import cv2
import numpy as np
from scipy.stats import spearmanr
from tqdm import tqdm

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from datasets.labelme import load_labelme  # noqa: E402
from inference.selection import GraspSelector, Instance, SelectionWeights  # noqa: E402
from sim_datagen.catalog import load_catalog  # noqa: E402


def load_scene(scene: Path):
    meta = json.loads((scene / "meta.json").read_text())
    sample = load_labelme(scene / f"{scene.name}.json", load_image=False)
    by_gid = {g: m for g, m in zip(sample.group_ids, sample.masks)}
    rgb = cv2.cvtColor(cv2.imread(str(scene / "rgb.png")), cv2.COLOR_BGR2RGB)
    depth = cv2.imread(str(scene / "depth.png"), cv2.IMREAD_UNCHANGED).astype(np.float32) / 1000.0
    depth[depth <= 0] = np.nan
    insts = [
        Instance(by_gid[d["group_id"]], d["class"], group_id=d["group_id"], completeness=d["completeness"],
                 on_top=d["on_top"])
        for d in meta["instances"]
        if d["group_id"] in by_gid
    ]
    K, T = np.asarray(meta["camera"]["K"]), np.asarray(meta["camera"]["T_world_cam"])
    return insts, rgb, depth, K, T


def evaluate(scenes, selector: GraspSelector) -> dict:
    rhos, rhos_area, top, top_area, base = [], [], [], [], []
    for insts, rgb, depth, K, T in scenes:
        if not insts:
            continue
        totals = np.array([s.total for s in selector.score(insts, rgb, depth, K, T)])
        area = np.array([float(i.mask.sum()) for i in insts])
        comp = np.array([i.completeness for i in insts])
        on_top = np.array([bool(i.on_top) for i in insts])
        if len(insts) >= 3 and np.ptp(comp) > 0:
            rhos.append(spearmanr(totals, comp).statistic)
            rhos_area.append(spearmanr(area, comp).statistic)
        top.append(on_top[int(np.argmax(totals))])
        top_area.append(on_top[int(np.argmax(area))])
        base.append(on_top.mean())
    return {
        "scenes": len(top),
        "spearman_mean": float(np.nanmean(rhos)),
        "spearman_median": float(np.nanmedian(rhos)),
        "top_on_top": float(np.mean(top)),
        "area_spearman_mean": float(np.nanmean(rhos_area)),
        "area_top_on_top": float(np.mean(top_area)),
        "random_top_on_top": float(np.mean(base)),
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--root", default="data/synth/v2")
    ap.add_argument("--split", default="test")
    ap.add_argument("--limit", type=int, default=0, help="first N scenes of the split (0 = all)")
    ap.add_argument("--grid", action="store_true", help="search a small weight grid and print the best")
    args = ap.parse_args(argv)
    root = Path(args.root)
    split = root / "splits" / f"{args.split}.txt"
    if not split.is_file():
        print(f"error: {split} not found (is the data set {root} generated?)", file=sys.stderr)
        return 2
    ids = [s for s in split.read_text().split() if s]
    ids = ids[: args.limit] if args.limit else ids
    scenes = [load_scene(root / s) for s in tqdm(ids, desc=f"load {args.split}")]
    catalog = load_catalog(root / "catalog.yaml" if (root / "catalog.yaml").is_file() else None)
    if args.grid:
        best = None
        for w_vis, w_edge, w_overlap, w_height in itertools.product((1.0,), (0, 0.25, 0.5), (0, 0.5, 1, 2), (0, 0.25, 0.5, 1)):
            w = SelectionWeights(w_vis=w_vis, w_edge=w_edge, w_overlap=w_overlap, w_height=w_height)
            r = evaluate(scenes, GraspSelector(catalog, w))
            key = r["spearman_mean"] + r["top_on_top"]
            print(f"vis {w_vis} edge {w_edge} overlap {w_overlap} height {w_height}: "
                  f"rho {r['spearman_mean']:.3f} top-on-top {r['top_on_top']:.3f}")
            if best is None or key > best[0]:
                best = (key, w, r)
        print("best:", best[1], json.dumps(best[2]))
        return 0
    r = evaluate(scenes, GraspSelector(catalog, SelectionWeights()))
    print(json.dumps(r, indent=1))
    print(
        f"{args.split} ({r['scenes']} scenes): Spearman rho vs completeness {r['spearman_mean']:.3f} "
        f"(median {r['spearman_median']:.3f}; mask area alone {r['area_spearman_mean']:.3f}); top pick on top "
        f"{100 * r['top_on_top']:.1f} % (mask area {100 * r['area_top_on_top']:.1f} %, random "
        f"{100 * r['random_top_on_top']:.1f} %)"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
