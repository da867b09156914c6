"""Part 2: ``python -m sim_datagen`` SIGKILLed at random moments across 2 shards, then resumed.

A reference set is generated without interruption (both shards side by side, as ``hydra/launcher=joblib``
runs them). The same config is then generated into a second folder by rounds of both shards that are each
SIGKILLed at a random moment (startup, mid-scene, mid-write, at the split rewrite: wherever it lands), until
``kills`` kills are done; a last round runs to completion. Then every scene folder must pass the contract check
(``datasets.scene_io.check_scene``), no temp folder may be left, every id must appear once (folders, meta
scene_id, split files) and the label files (LabelMe JSON, meta.json, splits/*.txt) must be byte-identical to the
reference.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from evaluation.reliability.common import Row

ROOT = Path(__file__).resolve().parents[2]


def _start(out: Path, shard: int, shards: int, n: int, seed: int, log_dir: Path, tag: str) -> subprocess.Popen:
    env = dict(os.environ, OMP_NUM_THREADS="1", MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"), PYTHONPATH=str(ROOT))
    log_dir.mkdir(parents=True, exist_ok=True)
    log = open(log_dir / f"{tag}_shard{shard}.log", "w")  # noqa: SIM115 (closed by the caller through proc)
    cmd = [
        sys.executable, "-m", "sim_datagen", f"out={out}", f"n_scenes={n}", f"seed={seed}",
        f"shard_id={shard}", f"num_shards={shards}", "progress=false", "preview=0",
        f"hydra.run.dir={log_dir / (tag + f'_{shard}')}",
    ]  # fmt: skip
    proc = subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=log, stderr=subprocess.STDOUT)
    proc._log = log  # type: ignore[attr-defined]
    return proc


def _finish(proc: subprocess.Popen, timeout: float | None = None) -> int:
    try:
        rc = proc.wait(timeout=timeout)
    finally:
        proc._log.close()  # type: ignore[attr-defined]
    return rc


def _scenes(out: Path) -> list[Path]:
    return sorted(p for p in out.glob("scene_*") if p.is_dir())


def label_files(out: Path) -> dict[str, bytes]:
    files = {}
    for d in _scenes(out):
        for name in (f"{d.name}.json", "meta.json"):
            p = d / name
            files[f"{d.name}/{name}"] = p.read_bytes() if p.is_file() else b"<missing>"
    for p in sorted((out / "splits").glob("*.txt")):
        files[f"splits/{p.name}"] = p.read_bytes()
    return files


def run(work: Path, n_scenes: int = 40, kills: int = 20, shards: int = 2, seed: int = 0, progress: bool = True) -> Row:
    from datasets.scene_io import check_scene

    row = Row("2 datagen killed + resumed")
    t0 = time.perf_counter()
    logs = work / "logs"
    ref = work / "reference"
    t_ref = time.perf_counter()
    procs = [_start(ref, k, shards, n_scenes, seed, logs, "reference") for k in range(shards)]
    first_scene = None
    while any(p.poll() is None for p in procs):
        if first_scene is None and _scenes(ref):
            first_scene = time.perf_counter() - t_ref
        time.sleep(0.05)
    rcs = [_finish(p) for p in procs]
    ref_s = time.perf_counter() - t_ref
    if any(rcs) or len(_scenes(ref)) != n_scenes:
        row.crashes += 1
        row.failures.append(f"the uninterrupted reference run failed (exit codes {rcs}); see {logs}")
        row.seconds = time.perf_counter() - t0
        return row
    startup = first_scene or 1.0
    per_scene = max(ref_s - startup, 0.1) / (n_scenes / shards)
    rng = np.random.default_rng(seed)
    out = work / "killed"
    done_kills, rounds = 0, 0
    landed = dict.fromkeys(
        ("before its first new scene", "while generating", "with its scenes all written", "missed (it had finished)"), 0
    )
    while done_kills < kills:
        rounds += 1
        have = {int(d.name[6:]) for d in _scenes(out)}
        remaining = [sum(1 for i in range(k, n_scenes, shards) if i not in have) for k in range(shards)]
        n_mine = [sum(1 for i in have if i % shards == k) for k in range(shards)]
        procs = [_start(out, k, shards, n_scenes, seed, logs, f"round{rounds:02d}") for k in range(shards)]
        start = time.perf_counter()
        # one random moment per shard, over the expected time of startup + this round's share of its remaining
        # scenes (so the kills spread over the whole generation instead of all landing after the last scene)
        rounds_left = max(1, -(-(kills - done_kills) // shards))
        moments = [rng.uniform(0.2, startup + (r / rounds_left + 1.0) * per_scene) for r in remaining]
        for k in np.argsort(moments):
            wait = moments[k] - (time.perf_counter() - start)
            if wait > 0:
                time.sleep(wait)
            if done_kills >= kills:
                break
            mine = sum(1 for d in _scenes(out) if int(d.name[6:]) % shards == k)
            if procs[k].poll() is None:
                os.kill(procs[k].pid, signal.SIGKILL)
                done_kills += 1
                key = "with its scenes all written" if mine == n_scenes // shards else (
                    "before its first new scene" if mine == n_mine[k] else "while generating")
                landed[key] += 1
            else:
                landed["missed (it had finished)"] += 1
        for p in procs:  # a shard not killed this round finishes normally
            _finish(p, timeout=600)
        if progress:
            print(f"  datagen kill round {rounds}: {done_kills}/{kills} kills, {len(_scenes(out))} scenes", flush=True)
    procs = [_start(out, k, shards, n_scenes, seed, logs, "final") for k in range(shards)]
    final_rcs = [_finish(p, timeout=600) for p in procs]
    row.cases = done_kills
    # --- checks ---------------------------------------------------------------------------------------
    problems = {d.name: check_scene(d) for d in _scenes(out)}
    bad = {k: v for k, v in problems.items() if v}
    temps = [p.name for p in out.iterdir() if p.name.startswith(".tmp_")]
    ids = [d.name for d in _scenes(out)]
    split_ids = [i for p in sorted((out / "splits").glob("*.txt")) for i in p.read_text().split()]
    dup = sorted({i for i in split_ids if split_ids.count(i) > 1})
    missing = sorted(set(f"scene_{i:06d}" for i in range(n_scenes)) - set(ids))
    a, b = label_files(ref), label_files(out)
    differ = sorted(k for k in set(a) | set(b) if a.get(k) != b.get(k))
    same_px = sum(
        (ref / d / f).read_bytes() == (out / d / f).read_bytes()
        for d in ids if (ref / d).is_dir() for f in ("rgb.png", "depth.png", "rgb_lr.png")
    )
    row.crashes = len(bad) + len(temps) + len(dup) + int(any(final_rcs))
    row.lost_or_modified = len(missing) + len(differ)
    row.accepted = len(ids) - len(bad)
    for k, v in list(bad.items())[:5]:
        row.failures.append(f"corrupt scene {k}: {v[:2]}")
    if temps:
        row.failures.append(f"temp folders left: {temps[:5]}")
    if dup:
        row.failures.append(f"duplicate ids in the splits: {dup[:5]}")
    if missing:
        row.failures.append(f"scenes missing after the resume: {missing[:10]}")
    if differ:
        row.failures.append(f"label files differing from the uninterrupted run: {differ[:10]}")
    if any(final_rcs):
        row.failures.append(f"the final resume exited {final_rcs}; see {logs}")
    row.seconds = time.perf_counter() - t0
    row.notes.append(
        f"{n_scenes} scenes, {shards} shards, {done_kills} SIGKILLs in {rounds} rounds (random moments; a shard was "
        f"killed: " + ", ".join(f"{v} {k}" for k, v in landed.items()) + f") + 1 final resume; reference run "
        f"{ref_s:.1f} s. "
        f"{len(ids)} scene folders, {len(bad)} fail the contract check, {len(temps)} temp folders left, "
        f"{len(dup)} duplicate ids, {len(missing)} missing; {len(a)} label files compared, {len(differ)} differ; "
        f"images byte-identical too: {same_px}/{3 * len(ids)}"
    )
    return row
