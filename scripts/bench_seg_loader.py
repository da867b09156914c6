"""Trainer throughput with data loading included, per input-pipeline setting: short real training runs.

    python scripts/bench_seg_loader.py --data data/synth/v2 --minutes 3 --threads 1 2 --cache ram none

Each setting is one ``python -m training model=yolo_easb experiment=seg_cpu`` run stopped by ``max_time``
(first epoch allowed to stop early, 2 validation batches, no test) on ``--limit`` scenes per split. Prints, per run,
the trainer's own figure (``RunSummary``: img/s of the training batches, data loading included, validation
excluded, and the share of that time spent waiting for the next batch) beside the ``uptime`` load averages
before and after, since the machine may be shared. Extra Hydra overrides go after ``--``.
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def run_one(args, threads: int, cache: str, workers: int, extra: list[str]) -> str:
    out_dir = Path(tempfile.mkdtemp(prefix=f"bench_loader_t{threads}_{cache}_w{workers}_"))
    cmd = [
        sys.executable, "-m", "training", f"model={args.model}", "experiment=seg_cpu", f"data.root={args.data}",
        f"torch_threads={threads}", f"data.cache={cache}", f"data.num_workers={workers}",
        f"data.limit_scenes={args.limit}", f"trainer.max_time=00:00:{args.minutes:02d}:00", "trainer.min_epochs=0",
        "+trainer.limit_val_batches=2", "test=false", "logger=csv", f"hydra.run.dir={out_dir}", *extra,
    ]  # fmt: skip
    env = dict(os.environ, OMP_NUM_THREADS=str(threads))
    before = os.getloadavg()
    proc = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True)
    after = os.getloadavg()
    m = re.search(r"train speed\s*:\s*(.*)", proc.stdout)
    figure = m.group(1).strip() if m else f"no figure (exit {proc.returncode}): {proc.stderr.strip()[-300:]}"
    return (
        f"threads {threads}  cache={cache:<4}  workers {workers}: {figure}   "
        f"[load before {before[0]:.2f} {before[1]:.2f}, after {after[0]:.2f} {after[1]:.2f}]  ({out_dir})"
    )


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--data", default="data/synth/v2")
    p.add_argument("--model", default="yolo_easb")
    p.add_argument("--minutes", type=int, default=3)
    p.add_argument("--limit", type=int, default=400, help="data.limit_scenes: scenes per split (decode time)")
    p.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    p.add_argument("--cache", nargs="+", default=["ram", "none"], choices=["ram", "none"])
    p.add_argument("--workers", type=int, nargs="+", default=[1])
    args, extra = p.parse_known_args()
    extra = [e for e in extra if e != "--"]
    for threads in args.threads:
        for cache in args.cache:
            for workers in args.workers:
                print(run_one(args, threads, cache, workers, extra), flush=True)


if __name__ == "__main__":
    main()
