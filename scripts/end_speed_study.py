"""Planning only: every recorded motion of a picking benchmark re-planned at other end-segment TCP caps.

    python scripts/end_speed_study.py outputs/bench/oracle50_cov 0.10,0.15,0.20,0.25

Each approach, transfer and push motion in ``<run>/attempts.jsonl`` (its four recorded waypoints) is planned
again by the cell's ``MotionPlanner`` with ``pipeline.motion.end_speed_m_s`` set to each cap (the drag keeps
its 3-5-3 timing and is left out); an episode's predicted time is its recorded simulated time less the time
saved. The recorded cap gives back the recorded durations. Prints, per cap, the median and slowest predicted
time to clear a tray (the trays emptied with all drugs removed), how many exceed 1.5 min, and the mean saving
per kind of motion. Picks made at another cap would choose among their candidate transfers again; this keeps
the recorded ones.
"""

import collections
import json
import sys

import numpy as np
from tqdm import tqdm

from inference.planner.planner import PlanningError
from inference.run import build, load_config


def main(run: str, speeds: list[float]) -> None:
    cfg = load_config(["perception=oracle"])
    _, pipe, _ = build(cfg)
    mp = pipe.motion
    attempts = [json.loads(line) for line in open(f"{run}/attempts.jsonl")]
    episodes = {e["seed"]: e for e in map(json.loads, open(f"{run}/episodes.jsonl"))}
    saved = {v: collections.defaultdict(float) for v in speeds}
    per_motion = {v: collections.defaultdict(list) for v in speeds}
    failed = collections.Counter()
    motions = [(a["episode_seed"], what, p) for a in attempts for what, p in (a.get("plan") or {}).items()
               if np.asarray(p.get("waypoints") or []).shape == (4, 6) and what != "drag" and p["duration_s"] >= 0.01]  # fmt: skip
    for seed, what, p in tqdm(motions, desc="re-planning", unit="motion"):
        wp = np.asarray(p["waypoints"], float)
        for v in speeds:
            mp.p.end_speed_m_s = v
            try:
                traj, _ = mp.plan(wp, what)
            except PlanningError:  # counted, and its recorded duration kept
                failed[v] += 1
                continue
            saved[v][seed] += p["duration_s"] - traj.duration
            per_motion[v][what].append(p["duration_s"] - traj.duration)
    for v in speeds:
        t = [(e["sim_time_s"] - saved[v][s]) / 60 for s, e in episodes.items()
             if e["end"] == "tray_empty" and e["removed"] == e["n_objects"]]  # fmt: skip
        print(f"end_speed {v:.2f}: median {np.median(t):.3f} slowest {max(t):.3f} min, over 1.5: "
              f"{sum(x > 1.5 for x in t)} of {len(t)}; mean s saved per motion: "
              + ", ".join(f"{w} {np.mean(x):.3f}" for w, x in per_motion[v].items())
              + f"; {failed[v]} of {len(motions)} failed to plan")  # fmt: skip


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    main(sys.argv[1], [float(s) for s in sys.argv[2].split(",")])
