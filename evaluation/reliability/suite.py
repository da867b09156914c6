"""Runs the parts, prints ONE table, writes it as Markdown (``report.md``) with the details (``details.json``)."""

from __future__ import annotations

import json
import os
import platform
import shutil
import subprocess
import tempfile
import time
import warnings
from datetime import datetime
from pathlib import Path

from evaluation.reliability.common import Row

ROOT = Path(__file__).resolve().parents[2]
COLUMNS = ("part", "cases", "clear errors", "warnings", "loaded (valid)", "crashes", "good items lost/modified", "time s")


def _tracked(path: str) -> bool:
    return subprocess.run(["git", "ls-files", "--error-unmatch", path], cwd=ROOT, capture_output=True).returncode == 0


def part1(work: Path, args: dict) -> list[Row]:
    from evaluation.reliability import catalog_cornell, fuzz, readers

    rows = [readers.labelme(work / "labelme")]
    rows.append(fuzz.run_fuzz(int(args["fuzz_examples"]), seed=int(args["seed"])))
    rows += list(readers.models(work / "models"))
    rows += readers.scenes(work / "scenes")
    rows.append(catalog_cornell.catalog(work / "catalog"))
    if _tracked("datasets/cornell.py"):
        rows.append(catalog_cornell.cornell(work / "cornell"))
    else:
        rows.append(Row("1 readers: Cornell grasp files", status="not built",
                        notes=["datasets/cornell.py (helper A) is not in the repository"]))
    return rows


def part2(work: Path, args: dict) -> list[Row]:
    from evaluation.reliability import datagen_kill

    return [datagen_kill.run(work, int(args["datagen_scenes"]), int(args["datagen_kills"]), seed=int(args["seed"]))]


def part3(work: Path, args: dict) -> list[Row]:
    from evaluation.reliability import planner_fuzz

    return [planner_fuzz.run(int(args["planner_problems"]), seed=int(args["seed"]),
                             workers=int(args.get("planner_workers", 1)))]


def part4(work: Path, args: dict, data_root: Path | None) -> list[Row]:
    from evaluation.reliability import readers, train_resume

    if data_root is None or not (data_root / "splits").is_dir():
        data_root = work / "data"
        readers.generate_scenes(data_root, 20, seed=int(args["seed"]))
    return [train_resume.run(work / "runs", data_root, int(args["train_epochs"]), seed=int(args["seed"]))]


def part5(work: Path, args: dict) -> list[Row]:
    from evaluation.reliability import episode_faults

    if not _tracked("inference/episode.py"):
        return [Row("5 episode loop, faults (excl. from time)", status="not built yet",
                    notes=["inference/episode.py (helper B2) is not in the repository"])]
    return [episode_faults.run(work, episodes=int(args.get("episodes", 2)), seed=int(args["seed"]))]


def render(rows: list[Row]) -> str:
    lines = ["| " + " | ".join(COLUMNS) + " |", "| " + " | ".join("---" for _ in COLUMNS) + " |"]
    for r in rows:
        if r.status != "ran":
            lines.append(f"| {r.part} | {r.status} | | | | | | |")
            continue
        lines.append(
            f"| {r.part} | {r.cases} | {r.clear_errors} | {r.warnings} | {r.accepted} | {r.crashes} | "
            f"{r.lost_or_modified} | {r.seconds:.1f} |"
        )
    return "\n".join(lines)


def _load() -> str:
    try:
        return ", ".join(f"{v:.2f}" for v in os.getloadavg())
    except OSError:
        return "?"


def run_suite(args: dict) -> int:
    parts = {int(p) for p in str(args["parts"]).split(",") if p.strip()}
    t0 = time.perf_counter()
    load_start = _load()
    work = Path(tempfile.mkdtemp(prefix="reliability_"))
    rows: list[Row] = []
    timed = 0.0
    print(f"reliability suite: parts {sorted(parts)}, work folder {work}, load average {load_start}", flush=True)
    warnings.filterwarnings("ignore", category=DeprecationWarning)
    try:
        for k, fn in ((1, part1), (2, part2), (3, part3), (4, None), (5, part5)):
            if k not in parts:
                continue
            t = time.perf_counter()
            print(f"--- part {k}", flush=True)
            try:
                if k == 4:
                    ref = work / "part2" / "reference"
                    new = part4(work / "part4", args, ref if ref.is_dir() else None)
                else:
                    new = fn(work / f"part{k}", args)
            except Exception as e:  # noqa: BLE001 - a broken part is a row with a crash, the others still run
                import traceback

                new = [Row(f"{k} (the part itself failed)", crashes=1, seconds=time.perf_counter() - t,
                           failures=[f"part {k}: {type(e).__name__}: {e}", traceback.format_exc(limit=6)])]
            rows += new
            if k != 5:
                timed += time.perf_counter() - t
            for r in new:
                print(f"    {r.part}: {r.status}, {r.cases} cases, {r.crashes} crashes, "
                      f"{r.lost_or_modified} lost/modified, {r.seconds:.1f} s", flush=True)
    finally:
        if not args["keep"]:
            shutil.rmtree(work, ignore_errors=True)
    wall = time.perf_counter() - t0
    table = render(rows)
    ok = all(r.ok for r in rows)
    head = (
        f"parts 1-4 wall time {timed / 60:.1f} min (target <= 20 min), whole run {wall / 60:.1f} min; "
        f"load average at start {load_start}, at end {_load()} ({os.cpu_count()} CPUs, {platform.node()}); "
        f"OMP_NUM_THREADS={os.environ.get('OMP_NUM_THREADS')}"
    )
    print("\n" + table + "\n\n" + head)
    for r in rows:
        for f in r.failures[:20]:
            print(f"  FAIL {f}")
    stamp = datetime.now().strftime("%Y-%m-%d_%H-%M-%S")
    out = Path(args["out"]) / stamp
    out.mkdir(parents=True, exist_ok=True)
    md = [f"# Reliability suite, {stamp}", "", f"`python -m evaluation.reliability {' '.join(f'{k}={v}' for k, v in args.items())}`",
          "", table, "", head, "", "Targets: parts 1-4 each 0 crashes and 0 lost or modified good items; parts 1-4 "
          "<= 20 min. A crash is an unhandled exception, an error that does not name the file, or a bad input "
          "loaded silently. Result: " + ("**all parts pass**" if ok else "**FAILURES** (listed below)"), ""]
    for r in rows:
        md.append(f"## {r.part}")
        md += [f"- {n}" for n in r.notes] or ["- (no notes)"]
        md += [f"- FAIL: {f}" for f in r.failures]
        md.append("")
    tmp = out / ".report.md.tmp"
    tmp.write_text("\n".join(md))
    tmp.replace(out / "report.md")
    (out / "details.json").write_text(json.dumps([r.__dict__ for r in rows], indent=1, default=str))
    print(f"report: {out / 'report.md'}")
    return 0 if ok else 1
