"""Which 3-5-3 optimiser the pipeline should use, measured on its real pick problems.

Reads the joint waypoints of the trajectories an episode run planned (``attempts.jsonl`` of
``python -m inference``: approach, transfer, retreat per attempt) and plans each again with every optimiser
under the pipeline's limits (joint velocity/acceleration, the 250 mm/s TCP cap), timing the planning (wall)
and the resulting trajectory duration.

    python scripts/bench_pick_planner.py outputs/bench/oracle50/attempts.jsonl --limit 60
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from inference.cell_layout import load_layout  # noqa: E402
from inference.planner.constraints import check  # noqa: E402
from inference.run import build_planner, load_config  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("attempts", help="attempts.jsonl of an inference run")
    ap.add_argument("--limit", type=int, default=60, help="number of trajectories (0 = all)")
    ap.add_argument("--optimisers", default="exact,ipso,pso")
    args = ap.parse_args(argv)
    path = Path(args.attempts)
    if not path.is_file():
        print(f"error: {path} not found; run python -m inference first", file=sys.stderr)
        return 2
    problems = []
    for line in path.read_text().splitlines():
        try:
            a = json.loads(line)
        except json.JSONDecodeError:
            continue
        for name, p in (a.get("plan") or {}).items():
            problems.append((name, np.asarray(p["waypoints"], float)))
    problems = problems[: args.limit] if args.limit else problems
    if not problems:
        print(f"error: no planned trajectory in {path}", file=sys.stderr)
        return 2
    layout = load_layout()
    rows = {}
    for opt in args.optimisers.split(","):
        planner = build_planner(load_config([f"planner={opt}"]), layout)
        walls, durs, ok = [], [], 0
        for _, wp in problems:
            t0 = time.perf_counter()
            traj = planner.plan(wp)
            walls.append(time.perf_counter() - t0)
            durs.append(traj.duration)
            ok += check(traj, planner.limits, planner.tcp).ok
        rows[opt] = (np.array(walls), np.array(durs), ok)
    ref = rows.get("exact", next(iter(rows.values())))[1]
    print(f"{len(problems)} pick trajectories from {path} (TCP cap {planner.limits.tcp_speed} m/s)")
    print("| optimiser | planning wall ms median / p95 | duration s mean | gap to exact, mean / max | pass check |")
    print("|---|---|---|---|---|")
    for opt, (w, d, ok) in rows.items():
        gap = (d - ref) / ref
        print(f"| {opt} | {1e3 * np.median(w):.1f} / {1e3 * np.percentile(w, 95):.1f} | {d.mean():.3f} | "
              f"{100 * gap.mean():+.3f} % / {100 * gap.max():+.3f} % | {ok}/{len(d)} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
