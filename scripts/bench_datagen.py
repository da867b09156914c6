"""Throughput of ``python -m sim_datagen`` with the default config, and the label statistics of a data set.

    python scripts/bench_datagen.py                 # generate 40 scenes (default config) into a temp dir
    python scripts/bench_datagen.py --n 100 --overrides render.shadows=false
    python scripts/bench_datagen.py --dataset data/synth/v1   # statistics only, of an existing set

Prints scenes/s (end to end: physics, all renders incl. amodal masks, labels, PNG/JSON writing), a per-stage
breakdown, the machine load (uptime), and: mean instances per scene, share of instances with
completeness < 0.9, share of scenes with at least one on-top, collision-free grasp.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
os.environ.setdefault("MUJOCO_GL", "egl")


def dataset_stats(root: Path) -> dict:
    metas = [json.loads(p.read_text()) for p in sorted(root.glob("scene_*/meta.json"))]
    insts = [i for m in metas for i in m["instances"]]
    good = [
        any(g["on_top"] and g["collision_free"] for i in m["instances"] for g in i["grasps"]) for m in metas
    ]
    return {
        "scenes": len(metas),
        "mean_instances_per_scene": round(len(insts) / max(len(metas), 1), 3),
        "share_completeness_lt_0.9": round(
            sum(i["completeness"] < 0.9 for i in insts) / max(len(insts), 1), 3
        ),
        "share_instances_on_top": round(sum(i["on_top"] for i in insts) / max(len(insts), 1), 3),
        "share_scenes_with_on_top_collision_free_grasp": round(sum(good) / max(len(metas), 1), 3),
        "mean_grasps_per_instance": round(sum(len(i["grasps"]) for i in insts) / max(len(insts), 1), 2),
    }


def bench(n: int, overrides: list[str]) -> dict:
    from hydra import compose, initialize_config_dir

    from sim_datagen.generate import SceneGenerator
    from sim_datagen.writer import write_scene

    out = Path(tempfile.mkdtemp(prefix="bench_datagen_"))
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        cfg = compose(config_name="datagen", overrides=[f"out={out}", *overrides])
    gen = SceneGenerator(cfg)
    gen.generate(10_000)  # warm-up (GL context, first compile), not timed
    t_gen = t_write = 0.0
    redraws = 0
    t0, c0 = time.perf_counter(), time.process_time()
    for i in range(n):
        a = time.perf_counter()
        scene = gen.generate(i)
        b = time.perf_counter()
        write_scene(scene, out)
        t_write += time.perf_counter() - b
        t_gen += b - a
        redraws += scene.stats["redraws"]
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    gen.close()
    return {
        "out": str(out), "n": n, "wall_s": round(wall, 2), "scenes_per_s": round(n / wall, 3),
        "cpu_s_per_scene": round(cpu / n, 3),  # all threads of this process (llvmpipe renders multi-threaded)
        "generate_ms": round(1000 * t_gen / n, 1), "write_ms": round(1000 * t_write / n, 1), "redraws": redraws,
        **dataset_stats(out),
    }  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=40, help="scenes to generate")
    ap.add_argument("--dataset", type=Path, help="only print the statistics of this data set")
    ap.add_argument("--overrides", nargs="*", default=[], help="Hydra overrides of conf/datagen.yaml")
    args = ap.parse_args()
    load = os.getloadavg()
    if args.dataset:
        print(json.dumps({"dataset": str(args.dataset), **dataset_stats(args.dataset)}, indent=1))
        return
    result = bench(args.n, args.overrides)
    result["uptime_load_1_5_15"] = [round(x, 2) for x in load]
    result["load_after"] = [round(x, 2) for x in os.getloadavg()]
    result["cpus"] = os.cpu_count()
    print(json.dumps(result, indent=1))
    print(
        f"datagen: {result['scenes_per_s']} scenes/s (1 process, default config), "
        f"{result['cpu_s_per_scene']} CPU s/scene, load {result['uptime_load_1_5_15']}"
    )


if __name__ == "__main__":
    main()
