"""Side by side, the 50-pile benchmark runs of ``scripts/picking_bench.sh``: grasp success, declutter, drugs lost,
mean transfer / approach, and the time to clear a tray (trays with all ten drugs in the box: median, slowest, how
many over the 1.5 min target).

    python scripts/picking_compare.py learned50_pack3 learned50_park
"""

import json
import sys
from pathlib import Path

import numpy as np


def summarise(run: Path) -> str:
    episodes = [json.loads(line) for line in (run / "episodes.jsonl").open()]
    attempts = [json.loads(line) for line in (run / "attempts.jsonl").open()]
    grasps = [a for a in attempts if a["kind"] == "grasp" and a["executed"]]
    ok = sum(a["success"] for a in grasps)
    declutter = sum(e["removed"] for e in episodes) / max(1, sum(e["n_objects"] for e in episodes))
    cleared = [e["sim_time_s"] / 60 for e in episodes if e["removed"] == e["n_objects"]]
    planned = [a["plan"] for a in grasps if "transfer" in (a.get("plan") or {})]
    transfer = np.mean([p["transfer"]["duration_s"] for p in planned]) if planned else float("nan")
    approach = np.mean([p["approach"]["duration_s"] for p in planned]) if planned else float("nan")
    lost = sum(len(e["lost"]) for e in episodes)
    clear = (f"median {np.median(cleared):.2f}, slowest {max(cleared):.2f} min, "
             f"{sum(c > 1.5 for c in cleared)} of {len(cleared)} over 1.5 min") if cleared else "no tray cleared"
    return (f"{run.name}: {len(episodes)} piles, grasp success {ok}/{len(grasps)} = {100 * ok / max(1, len(grasps)):.1f} %, "
            f"declutter {100 * declutter:.1f} %, lost {lost}, transfer {transfer:.2f} s, approach {approach:.2f} s; {clear}")


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    for name in sys.argv[1:]:
        run = Path(name) if Path(name).is_dir() else Path("outputs/bench") / name
        if not (run / "episodes.jsonl").is_file():
            sys.exit(f"error: {run}/episodes.jsonl not found; run scripts/picking_bench.sh learned|oracle {name} first")
        print(summarise(run))
