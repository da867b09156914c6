"""Part 4: a small segmentation training SIGKILLed mid-epoch, then resumed from its ``last.ckpt``.

Three runs of the same short config (YOLO-EASB-n, ``experiment=seg_smoke``, 1 thread) on a small generated set:
A uninterrupted (seed 0), C uninterrupted with another seed (the noise scale), and B: killed at a random moment
of its last epoch (after ``last.ckpt`` of the one before), then resumed into the same run folder with
``ckpt_path=B/checkpoints/last.ckpt hydra.run.dir=B``. Checks: the resume starts from the checkpoint's step (not
0) and ends at A's step; B's final validation metrics are within noise of A's (|B - A| <= max(2 |C - A|, tol));
the rows of ``metrics.csv`` written before the kill are still there after the resume, and so is the killed run's
rerun recording.
"""

from __future__ import annotations

import csv
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from evaluation.reliability.common import Row

ROOT = Path(__file__).resolve().parents[2]
METRICS = ("train/loss_epoch", "val/mask_map50", "val/box_map50")
ABS_TOL = {"train/loss_epoch": 0.01, "val/mask_map50": 0.02, "val/box_map50": 0.02}


def _cmd(data_root: Path, run_dir: Path, epochs: int, seed: int, extra=()) -> list[str]:
    return [
        sys.executable, "-m", "training", "model=yolo_easb", "experiment=seg_smoke", f"data.root={data_root}",
        f"trainer.max_epochs={epochs}", f"seed={seed}", "torch_threads=1", "data.num_workers=0", "test=false",
        "model.log_samples=0", "trainer.enable_progress_bar=false", f"hydra.run.dir={run_dir}", *extra,
    ]  # fmt: skip


def _env() -> dict:
    return dict(os.environ, OMP_NUM_THREADS="1", PYTHONPATH=str(ROOT), OMP_WAIT_POLICY="PASSIVE")


def _run(cmd: list[str], log: Path, timeout: float = 900) -> int:
    with open(log, "a") as fh:
        return subprocess.run(cmd, cwd=ROOT, env=_env(), stdout=fh, stderr=subprocess.STDOUT, timeout=timeout).returncode


def read_metrics(run_dir: Path) -> list[dict]:
    p = run_dir / "metrics.csv"
    if not p.is_file():
        return []
    with open(p, newline="") as fh:
        return list(csv.DictReader(fh))


def final_values(rows: list[dict]) -> dict[str, float]:
    out = {}
    for key in METRICS:
        vals = [float(r[key]) for r in rows if r.get(key) not in (None, "")]
        if vals:
            out[key] = vals[-1]
    return out


def max_step(rows: list[dict]) -> int:
    return max((int(float(r["step"])) for r in rows if r.get("step") not in (None, "")), default=-1)


def _ckpt(path: Path) -> dict:
    import torch

    return torch.load(path, map_location="cpu", weights_only=False)


def run(work: Path, data_root: Path, epochs: int = 3, seed: int = 0, progress: bool = True) -> Row:
    row = Row("4 training killed + resumed")
    t0 = time.perf_counter()
    work.mkdir(parents=True, exist_ok=True)
    A, B, C = work / "A_uninterrupted", work / "B_killed", work / "C_other_seed"
    for d, s in ((A, seed), (C, seed + 1)):
        rc = _run(_cmd(data_root, d, epochs, s), work / f"{d.name}.log")
        if rc != 0:
            row.crashes += 1
            row.failures.append(f"uninterrupted run {d.name} exited {rc}; see {work / (d.name + '.log')}")
            row.seconds = time.perf_counter() - t0
            return row
        if progress:
            print(f"  training run {d.name} done ({time.perf_counter() - t0:.0f} s)", flush=True)
    # B: start, wait for last.ckpt of epoch epochs-1, kill at a random moment of the last epoch
    rng = np.random.default_rng(seed)
    last = B / "checkpoints" / "last.ckpt"
    with open(work / "B_killed.log", "w") as fh:
        proc = subprocess.Popen(_cmd(data_root, B, epochs, seed), cwd=ROOT, env=_env(), stdout=fh, stderr=subprocess.STDOUT)
        seen, epoch_end = None, {}  # checkpoint epoch -> when its last.ckpt appeared
        try:
            while proc.poll() is None and (epochs - 2) not in epoch_end:
                m = last.stat().st_mtime_ns if last.is_file() else None
                if m is not None and m != seen:
                    try:
                        epoch_end.setdefault(int(_ckpt(last)["epoch"]), time.perf_counter())
                        seen = m
                    except Exception:  # noqa: BLE001 - caught mid-write: read it again
                        pass
                time.sleep(0.05)
            times = sorted(epoch_end.values())
            epoch_s = times[-1] - times[-2] if len(times) >= 2 else 10.0
            frac = float(rng.uniform(0.2, 0.8))
            time.sleep(frac * epoch_s)
            killed = proc.poll() is None
            if killed:
                os.kill(proc.pid, signal.SIGKILL)
            proc.wait(timeout=60)
        finally:
            if proc.poll() is None:
                proc.kill()
    row.cases = 1
    if not killed or not last.is_file():
        row.crashes += 1
        row.failures.append(f"run B was not killed mid-epoch (finished first or no last.ckpt); see {work}")
        row.seconds = time.perf_counter() - t0
        return row
    ck = _ckpt(last)
    rows_before = read_metrics(B)
    # the logged step of the checkpoint: the last row of its epoch (global_step counts optimizer steps, which
    # gradient accumulation makes fewer than the logged batch steps)
    saved_step = max((int(float(r["step"])) for r in rows_before if r.get("epoch") not in (None, "")
                      and int(float(r["epoch"])) == int(ck["epoch"])), default=-1)  # fmt: skip
    rrd_before = sorted(p.name for p in B.glob("*.rrd"))
    rrd_size = {p.name: p.stat().st_size for p in B.glob("*.rrd")}
    rc = _run(_cmd(data_root, B, epochs, seed, [f"ckpt_path={last}"]), work / "B_resumed.log")
    rows_after = read_metrics(B)
    if rc != 0:
        row.crashes += 1
        row.failures.append(f"the resume exited {rc}; see {work / 'B_resumed.log'}")
    # --- checks -----------------------------------------------------------------------------------------
    a, b, c = final_values(read_metrics(A)), final_values(rows_after), final_values(read_metrics(C))
    end_a, end_b = max_step(read_metrics(A)), max_step(rows_after)
    first_new = [int(float(r["step"])) for r in rows_after[len(rows_before):] if r.get("step")]
    resumed_from = min(first_new) if first_new else -1
    kept = rows_after[: len(rows_before)] == rows_before and len(rows_after) > len(rows_before)
    rrd_kept = all((B / n).is_file() and (B / n).stat().st_size >= rrd_size[n] for n in rrd_before)
    rrd_new = len(list(B.glob("*.rrd"))) > len(rrd_before)
    within = {}
    for k in METRICS:
        if k in a and k in b and k in c:
            band = max(2 * abs(c[k] - a[k]), ABS_TOL[k])
            within[k] = (abs(b[k] - a[k]), band, abs(b[k] - a[k]) <= band)
    checks = {
        "resume starts from the saved step": saved_step > 0 and saved_step <= resumed_from <= saved_step + 1,
        "ends at the uninterrupted run's step": end_b == end_a,
        "metrics within noise": bool(within) and all(v[2] for v in within.values()),
        "metrics.csv rows of the killed run kept, new rows appended": kept,
        "rerun recording of the killed run kept": rrd_kept,
        "the resume recorded rerun data too": rrd_new or any(
            (B / n).stat().st_size > rrd_size[n] for n in rrd_before if (B / n).is_file()),
    }
    for name, ok in checks.items():
        if not ok:
            row.lost_or_modified += 1
            row.failures.append(f"training resume: NOT {name}")
    row.accepted = int(all(checks.values()))
    row.seconds = time.perf_counter() - t0
    row.notes.append(
        f"killed at {frac:.0%} of epoch {epochs} (last.ckpt: epoch {int(ck['epoch']) + 1}, logged step {saved_step}, "
        f"optimizer step {int(ck['global_step'])}); resumed run logged from step "
        f"{resumed_from}, ended at step {end_b} (uninterrupted: {end_a}); metrics.csv {len(rows_before)} rows before "
        f"the resume, {len(rows_after)} after; rerun files before {rrd_before}, after "
        f"{sorted(p.name for p in B.glob('*.rrd'))}"
    )
    row.notes.append(
        "final validation |resumed - uninterrupted| vs noise band max(2|other seed - uninterrupted|, tol): "
        + ", ".join(f"{k} {d:.4f} <= {band:.4f}: {ok}" for k, (d, band, ok) in within.items())
        + f"; A {a}, B {b}, C {c}"
    )
    for name, ok in checks.items():
        row.notes.append(f"{name}: {ok}")
    return row
