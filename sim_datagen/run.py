"""The data-set job behind ``python -m sim_datagen``: validate the config, generate this shard's missing
scenes (scene i belongs to shard ``i % num_shards``), then rewrite splits, catalog and previews.

Resumable: finished ``scene_XXXXXX`` folders are skipped, stale temp folders are removed first.
"""

from __future__ import annotations

import json
import logging
import os
import time
from pathlib import Path

import yaml
from omegaconf import DictConfig, OmegaConf
from tqdm import tqdm

from datasets.errors import ConfigError
from sim_datagen.writer import (
    clean_stale_temps,
    dataset_lock,
    finished_indices,
    write_scene,
    write_splits_and_catalog,
)

log = logging.getLogger("sim_datagen")


def validate(cfg: DictConfig) -> None:
    """Raise ConfigError (one line, naming the key) for a config that cannot work."""

    def need(ok: bool, key: str, msg: str) -> None:
        if not ok:
            raise ConfigError(f"{key}: {msg}")

    def number(key: str, kind=int):
        value = OmegaConf.select(cfg, key)
        try:
            return kind(value)
        except (TypeError, ValueError):
            raise ConfigError(f"{key}: must be a{'n integer' if kind is int else ' number'}, got {value!r}") from None

    need(number("n_scenes") >= 0, "n_scenes", f"must be >= 0, got {cfg.n_scenes}")
    need(number("num_shards") >= 1, "num_shards", f"must be >= 1, got {cfg.num_shards}")
    need(
        0 <= number("shard_id") < number("num_shards"),
        "shard_id",
        f"must be in [0, num_shards={cfg.num_shards}), got {cfg.shard_id}",
    )
    need(number("min_drugs") >= 1, "min_drugs", f"must be >= 1, got {cfg.min_drugs}")
    need(number("max_drugs") <= 10, "max_drugs", f"at most 10 drugs fit the tray, got {cfg.max_drugs}")
    need(
        number("min_drugs") <= number("max_drugs"),
        "min_drugs",
        f"min_drugs={cfg.min_drugs} > max_drugs={cfg.max_drugs}",
    )
    need(
        len(cfg.split_ratios) == 3 and min(cfg.split_ratios) >= 0 and sum(cfg.split_ratios) > 0,
        "split_ratios",
        f"need 3 non-negative train/val/test weights, got {list(cfg.split_ratios)}",
    )
    need(number("preview") >= 0, "preview", f"must be >= 0, got {cfg.preview}")
    need(
        number("settle.max_sim_s", float) > number("settle.min_sim_s", float),
        "settle.max_sim_s",
        "must exceed settle.min_sim_s",
    )
    need(0 < number("lowres.scale", float) <= 1, "lowres.scale", f"must be in (0, 1], got {cfg.lowres.scale}")
    need(number("render.tex_px") >= 8, "render.tex_px", f"must be >= 8, got {cfg.render.tex_px}")
    out = Path(str(cfg.out))
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise ConfigError(f"out: cannot create {out} ({err.strerror}); choose a writable folder") from err
    if not os.access(out, os.W_OK | os.X_OK):
        raise ConfigError(f"out: {out} is not writable; choose a writable folder")


# keys that do not change what a scene looks like: runs differing only in these may share a data set
RUN_ONLY_KEYS = ("out", "n_scenes", "shard_id", "num_shards", "preview", "progress", "fsync", "split_ratios")
MANIFEST = "datagen_config.yaml"


def check_same_config(root: Path, cfg: DictConfig) -> None:
    """A data set folder holds scenes of one config: refuse to mix, write the manifest on first use."""
    conf = OmegaConf.to_container(cfg, resolve=True)
    conf = {k: v for k, v in conf.items() if k not in RUN_ONLY_KEYS and k != "hydra"}
    path = root / MANIFEST
    if path.is_file():
        old = yaml.safe_load(path.read_text())
        if old != conf:
            diff = sorted(k for k in set(old) | set(conf) if old.get(k) != conf.get(k))
            raise ConfigError(
                f"out: {root} was generated with a different config ({', '.join(diff)} differ, see {path}); "
                "use another out, or the same settings to resume"
            )
        return
    existing = sorted(root.glob("scene_*/meta.json"))
    if existing:
        seed = json.loads(existing[0].read_text()).get("seed")
        if seed != int(cfg.seed):
            raise ConfigError(f"seed: {root} holds scenes of seed={seed}, not {cfg.seed}; use another out")
    tmp = root / f".{MANIFEST}.{os.getpid()}.tmp"
    tmp.write_text(yaml.safe_dump(conf, sort_keys=True))
    os.replace(tmp, path)


def run(cfg: DictConfig) -> dict:
    """Generate this shard's missing scenes of ``cfg.out``; return a summary."""
    validate(cfg)
    from sim_datagen.catalog import load_catalog
    from sim_datagen.generate import SceneGenerator, SceneRejected

    root = Path(str(cfg.out))
    catalog = load_catalog(cfg.sim.catalog)
    shard, shards = int(cfg.shard_id), int(cfg.num_shards)
    with dataset_lock(root):
        check_same_config(root, cfg)
        removed = clean_stale_temps(root, shard, shards)
    if removed:
        log.info("removed %d stale temp folder(s): %s", len(removed), ", ".join(removed[:5]))
    done = finished_indices(root)
    todo = [i for i in range(shard, int(cfg.n_scenes), shards) if i not in done]
    log.info(
        "shard %d/%d: %d scene(s) to generate into %s (%d already there)",
        shard,
        shards,
        len(todo),
        root,
        len(done),
    )
    gen = SceneGenerator(cfg, catalog)
    t0 = time.perf_counter()
    n_inst = n_redraw = 0
    failed: list[int] = []
    try:
        bar = tqdm(
            todo,
            desc=f"datagen shard {shard}",
            position=shard,
            unit="scene",
            disable=not cfg.progress,
            dynamic_ncols=True,
        )
        for index in bar:
            try:
                scene = gen.generate(index)
            except SceneRejected as err:  # every re-draw failed: report it, finish the others
                log.warning("scene %d skipped: %s after %d re-draws", index, err, cfg.settle.max_redraws)
                failed.append(index)
                continue
            write_scene(scene, root, fsync=bool(cfg.fsync))
            n_inst += len(scene.meta["instances"])
            n_redraw += scene.stats.get("redraws", 0)
    finally:
        gen.close()
    wall = time.perf_counter() - t0
    with dataset_lock(root):
        counts = write_splits_and_catalog(root, int(cfg.seed), tuple(cfg.split_ratios), catalog)
        preview_paths = _maybe_preview(cfg, root, catalog, fresh=[i for i in todo if i not in failed])
    summary = {
        "out": str(root),
        "shard_id": shard,
        "generated": len(todo) - len(failed),
        "failed": failed,
        "wall_s": round(wall, 2),
        "scenes_per_s": round((len(todo) - len(failed)) / wall, 3) if wall > 0 and todo else None,
        "mean_instances": round(n_inst / (len(todo) - len(failed)), 2) if len(todo) > len(failed) else None,
        "redraws": n_redraw,
        "splits": counts,
        "preview": preview_paths,
    }
    log.info("done: %s", summary)
    return summary


def _maybe_preview(cfg: DictConfig, root: Path, catalog, fresh: list[int]) -> list[str]:
    """Contact sheet + rerun recording of the first ``preview`` scenes, once they all exist; rewritten only
    when missing or when this run wrote one of those scenes."""
    n = min(int(cfg.preview), int(cfg.n_scenes))
    if n == 0 or not all(i in finished_indices(root) for i in range(n)):
        return []
    have = (root / "contact_sheet.png").is_file() and (root / "preview.rrd").is_file()
    if have and not any(i < n for i in fresh):
        return []
    from sim_datagen.preview import write_previews

    return [str(p) for p in write_previews(root, list(range(n)), catalog)]
