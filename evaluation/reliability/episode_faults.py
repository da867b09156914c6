"""Part 5: helper B2's fault-injection run of the pick-and-place loop, ``python -m inference faults=all10``
(IK failure, planning failure, slip, NaN depth, empty detections, collisions, each at 10 %), read back from its
``episodes.jsonl`` / ``attempts.jsonl``. A crash is a non-zero exit or a loop error (an exception the loop had to
catch with its last-resort handler); every failed attempt must carry its cause."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

from evaluation.reliability.common import Row

ROOT = Path(__file__).resolve().parents[2]


def _jsonl(path: Path) -> list[dict]:
    if not path.is_file():
        return []
    return [json.loads(x) for x in path.read_text().splitlines() if x.strip()]


def run(work: Path, episodes: int = 2, seed: int = 0, timeout: float = 1800) -> Row:
    row = Row("5 episode loop, faults (excl. from time)")
    t0 = time.perf_counter()
    out = work / "infer"
    cmd = [sys.executable, "-m", "inference", "faults=all10", f"episodes={episodes}", f"seed={seed}", f"out={out}",
           "record=false", "progress=false", "threads=1"]  # fmt: skip
    env = dict(os.environ, OMP_NUM_THREADS="1", PYTHONPATH=str(ROOT))
    work.mkdir(parents=True, exist_ok=True)
    with open(work / "infer.log", "w") as fh:
        rc = subprocess.run(cmd, cwd=ROOT, env=env, stdout=fh, stderr=subprocess.STDOUT, timeout=timeout).returncode
    eps, attempts = _jsonl(out / "episodes.jsonl"), [a for a in _jsonl(out / "attempts.jsonl") if a.get("type") == "attempt"]
    failed = [a for a in attempts if not a.get("success")]
    no_cause = [a for a in failed if not a.get("cause")]
    loop_errors = sum(int(e.get("loop_errors", 0)) for e in eps)
    fired = Counter(f for a in attempts for f in (a.get("faults") or []))
    causes = Counter(str(a.get("cause", "")).split(":")[0] for a in failed)
    row.cases = len(attempts)
    row.clear_errors = len(failed) - len(no_cause)
    row.accepted = len(attempts) - len(failed)
    row.crashes = loop_errors + int(rc != 0) + len(no_cause)
    if rc != 0:
        tail = (work / "infer.log").read_text()[-400:]
        row.failures.append(f"python -m inference faults=all10 exited {rc}: {tail}")
    if loop_errors:
        errs = [a.get("cause", "")[:150] for a in attempts if str(a.get("cause", "")).startswith("error")]
        row.failures.append(f"{loop_errors} loop errors (caught by the last-resort handler): {errs[:3]}")
    if no_cause:
        row.failures.append(f"{len(no_cause)} failed attempts without a cause")
    row.seconds = time.perf_counter() - t0
    row.notes.append(
        f"{len(eps)} episodes, {len(attempts)} attempts: {row.accepted} succeeded, {len(failed)} failed with their "
        f"cause ({dict(causes)}); faults fired {dict(fired)}; episode ends {dict(Counter(e.get('end') for e in eps))}"
    )
    return row
