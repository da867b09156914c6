"""Crash-safe writing of the data set: each scene goes to a temp folder that is renamed into place, the
split files and catalog are rewritten atomically from the folder listing, and stale temp folders of dead
runs are cleaned up.

A folder named ``scene_XXXXXX`` only ever appears through ``os.rename`` of a complete temp folder, so a
reader (or a resumed run) can take every such folder as complete.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import re
import shutil
import socket
from pathlib import Path

import cv2

from datasets.splits import make_splits, write_splits
from sim_datagen.catalog import DrugSpec, save_catalog

SCENE_RE = re.compile(r"^scene_(\d{6,})$")
TMP_RE = re.compile(r"^\.tmp_scene_(\d{6,})_(.+)_(\d+)$")
ROOT_TMP_RE = re.compile(
    r"^\..+\.(\d+)\.tmp(\.\w+)?$"
)  # .catalog.yaml.<pid>.tmp, .preview.<pid>.tmp.rrd, ...


def _host() -> str:
    return re.sub(r"[^A-Za-z0-9-]", "-", socket.gethostname())


def _dump_json(obj, path: Path) -> None:
    with open(path, "w") as fh:
        json.dump(obj, fh, indent=1)


def write_scene(scene, root: str | Path, fsync: bool = False) -> Path:
    """Write ``scene`` as ``root/scene_XXXXXX/`` (rgb.png, depth.png, rgb_lr.png, <id>.json, meta.json).

    The rename alone makes the folder safe against a killed process; ``fsync`` also makes it safe against
    power loss (the data reach the disk before the folder becomes visible), at some speed cost."""
    root = Path(root)
    final = root / scene.scene_id
    tmp = root / f".tmp_{scene.scene_id}_{_host()}_{os.getpid()}"
    if tmp.exists():
        shutil.rmtree(tmp)
    tmp.mkdir(parents=True)
    try:
        cv2.imwrite(str(tmp / "rgb.png"), cv2.cvtColor(scene.rgb, cv2.COLOR_RGB2BGR))
        cv2.imwrite(str(tmp / "rgb_lr.png"), cv2.cvtColor(scene.rgb_lr, cv2.COLOR_RGB2BGR))
        cv2.imwrite(str(tmp / "depth.png"), scene.depth_mm)
        _dump_json(scene.labelme, tmp / f"{scene.scene_id}.json")
        _dump_json(scene.meta, tmp / "meta.json")
        if fsync:
            for f in tmp.iterdir():
                with open(f, "rb") as fh:
                    os.fsync(fh.fileno())
        os.rename(tmp, final)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return final


def finished_indices(root: str | Path) -> set[int]:
    root = Path(root)
    if not root.is_dir():
        return set()
    out = set()
    for entry in os.scandir(root):
        m = SCENE_RE.match(entry.name)
        if m and entry.is_dir():
            out.add(int(m.group(1)))
    return out


def pid_alive(pid: int) -> bool:
    """Is process ``pid`` running on this host (one we may not signal counts as running)?"""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def clean_stale_temps(root: str | Path, shard_id: int, num_shards: int) -> list[str]:
    """Remove temp folders left by killed runs: those of this shard's scenes, and those of dead processes on
    this host. Temp folders of live runs of other shards are left alone."""
    root = Path(root)
    removed = []
    if not root.is_dir():
        return removed
    for entry in os.scandir(root):
        m = TMP_RE.match(entry.name)
        if not m:
            r = ROOT_TMP_RE.match(entry.name)
            if r and entry.is_file() and not pid_alive(int(r.group(1))):
                os.unlink(entry.path)
                removed.append(entry.name)
            continue
        index, host, pid = int(m.group(1)), m.group(2), int(m.group(3))
        mine = index % num_shards == shard_id and pid != os.getpid()
        dead_here = host == _host() and not pid_alive(pid)
        if mine or dead_here:
            shutil.rmtree(entry.path, ignore_errors=True)
            removed.append(entry.name)
    return removed


@contextlib.contextmanager
def dataset_lock(root: str | Path):
    """Exclusive lock for root-level files (splits, catalog, previews) shared by concurrent shards."""
    with open(Path(root) / ".lock", "a+") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


def write_splits_and_catalog(root: str | Path, seed: int, ratios, catalog: list[DrugSpec]) -> dict[str, int]:
    """Rewrite splits/{train,val,test}.txt (datasets.splits: seeded 7:2:1 of the sorted ids) and catalog.yaml from the finished scenes (call under dataset_lock)."""
    root = Path(root)
    ids = [f"scene_{i:06d}" for i in sorted(finished_indices(root))]
    parts = make_splits(ids, ratios, seed)
    write_splits(root, parts)
    tmp = root / f".catalog.yaml.{os.getpid()}.tmp"
    save_catalog(catalog, tmp)
    os.replace(tmp, root / "catalog.yaml")
    return {k: len(v) for k, v in parts.items()}
