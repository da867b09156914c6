"""``python -m sim_datagen.relabel root=data/synth/v2``: bring a data set's grasp labels to the current rule.

The grasp labels (``meta.json`` ``instances[*].grasps``) are decided on the noise-free render, which a data set
does not keep. This rebuilds each scene from its ``meta.json`` poses with the data set's own config
(``datagen_config.yaml``, ``catalog.yaml``), renders depth and segmentation again, and re-labels the grasps
with ``sim_datagen.grasps.image_grasps`` as it is now (``GRASP_LABELS_VERSION``). Images, depth.png and the
LabelMe polygons are not touched; only each grasp's ``collision_free`` and ``on_top`` may change, and
``meta.json`` records ``grasp_labels``.

- A scene whose re-render does not reproduce it (an instance's visible pixels off by more than
  ``max_visible_change`` of its ``visible_px``, or another grasp list) is reported and left as it was.
- Each ``meta.json`` is replaced atomically (temp file, then rename); an interrupted run loses nothing and a
  re-run skips the scenes already at the current version (``force=true`` redoes them).

**Denser grasp candidates** (``grasps.n_along=7``, ``grasps.n_angles_unconstrained=...``): the candidate list itself is made again with those parameters, so a set gains the positions
between its old ones. The old candidates must be among the new ones (``n_along`` 3 -> 5, 7, ...: ``linspace``
keeps its ends and its middle), a check that the re-render reproduces the scene; each scene records the
parameters it was labelled with (``meta.json`` ``grasp_candidates``), and a re-run skips the scenes already at
them. With three positions along a body and a 20 mm jaw, a correct grasp half-way between two labelled positions
overlaps neither by IoU > 0.25, so the rectangle metric calls it wrong (README, "Denser grasp candidates").
"""

from __future__ import annotations

import json
import os
import sys
from dataclasses import dataclass, field
from pathlib import Path

import hydra
import numpy as np
from omegaconf import DictConfig, OmegaConf

from sim_datagen import gl  # noqa: F401  (MUJOCO_GL=egl before mujoco loads)

import mujoco  # noqa: E402  isort: skip
from sim_datagen.catalog import load_catalog
from sim_datagen.cell import build_cell_spec, scene_from_meta
from sim_datagen.generate import SceneGenerator
from sim_datagen.grasps import GRASP_LABELS_VERSION


@dataclass
class RelabelStats:
    scenes: int = 0
    relabelled: int = 0
    skipped_current: int = 0
    grasps: int = 0
    blocked_to_free: int = 0
    free_to_blocked: int = 0
    on_top_changed: int = 0
    added: int = 0  # grasp candidates added (denser ``grasps.*`` than the scene had)
    bad: list[str] = field(default_factory=list)


class Relabeller:
    """The data set's generator (config, catalog, renderer), used to label re-rendered scenes."""

    def __init__(self, root: Path, grasps: dict | None = None):
        cfg_path = root / "datagen_config.yaml"
        if not cfg_path.is_file():
            raise FileNotFoundError(f"{cfg_path} not found: root must be a data set written by sim_datagen")
        self.root = root
        self.cfg = OmegaConf.load(cfg_path)
        self.set_candidates = candidate_params(self.cfg)  # what the set's scenes were written with
        bad = sorted(set(grasps or {}) - set(self.cfg.grasps))
        if bad:
            raise KeyError(f"grasps: unknown key(s) {bad}; known: {sorted(self.cfg.grasps)}")
        for k, v in (grasps or {}).items():
            self.cfg.grasps[k] = v
        self.candidates = candidate_params(self.cfg)  # what this relabel writes
        cat_path = root / "catalog.yaml"
        self.catalog = load_catalog(cat_path if cat_path.is_file() else self.cfg.sim.catalog)
        self.by_name = {s.short: s for s in self.catalog}
        self.gen = SceneGenerator(self.cfg, catalog=self.catalog)

    def labels(self, meta: dict) -> list[dict]:
        """The ``instances`` that the current labelling gives the scene of ``meta`` (its poses and camera)."""
        placements, look = scene_from_meta(meta, self.by_name, f"{self.root}/catalog.yaml vs meta.json")
        T = np.asarray(meta["camera"]["T_world_cam"], float)
        spec = build_cell_spec(placements, self.gen.params, look)
        model = spec.compile()
        data = mujoco.MjData(model)
        mujoco.mj_forward(model, data)
        r = self.gen.renderer
        r.set_model(model)
        geom_map, depth = r.segment_depth(data)
        K = np.asarray(meta["camera"]["K"], float)
        instances, _, _ = self.gen.label_instances(model, data, placements, geom_map, depth, K, T)
        return instances

    def relabel(self, scene_dir: Path, max_visible_change: float, force: bool, stats: RelabelStats) -> None:
        path = scene_dir / "meta.json"
        meta = json.loads(path.read_text())
        stats.scenes += 1
        had = meta.get("grasp_candidates", self.set_candidates)
        if meta.get("grasp_labels") == GRASP_LABELS_VERSION and had == self.candidates and not force:
            stats.skipped_current += 1
            return
        regrasp = had != self.candidates
        new = self.labels(meta)
        for old_i, new_i in zip(meta["instances"], new, strict=True):
            vis = int(old_i["visible_px"])
            if abs(int(new_i["visible_px"]) - vis) > max(2, max_visible_change * vis):
                raise ValueError(
                    f"instance {old_i['group_id']}: visible_px {vis} re-renders as {new_i['visible_px']}"
                )
            old_c, new_c = _keys(old_i), _keys(new_i)
            if (not set(old_c) <= set(new_c)) if regrasp else old_c != new_c:
                raise ValueError(f"instance {old_i['group_id']}: the re-render gives other grasp candidates")
        grasps = freed = blocked = on_top = added = 0  # counted once the scene is written
        for old_i, new_i in zip(meta["instances"], new):
            by_key = dict(zip(_keys(new_i), new_i["grasps"]))
            for k, g_old in zip(_keys(old_i), old_i["grasps"]):
                g_new = by_key[k]
                grasps += 1
                freed += (not g_old["collision_free"]) and g_new["collision_free"]
                blocked += g_old["collision_free"] and not g_new["collision_free"]
                on_top += g_old["on_top"] != g_new["on_top"]
                g_old["collision_free"], g_old["on_top"] = g_new["collision_free"], g_new["on_top"]
            if regrasp:
                added += len(new_i["grasps"]) - len(old_i["grasps"])
                old_i["grasps"] = new_i["grasps"]
        meta["grasp_labels"] = GRASP_LABELS_VERSION
        if regrasp or "grasp_candidates" in meta:
            meta["grasp_candidates"] = self.candidates
        tmp = path.with_name(f".meta.json.{os.getpid()}.tmp")
        tmp.write_text(json.dumps(meta, indent=1))
        os.replace(tmp, path)
        stats.relabelled += 1
        stats.grasps += grasps
        stats.blocked_to_free += freed
        stats.free_to_blocked += blocked
        stats.on_top_changed += on_top
        stats.added += added


def candidate_overrides(cfg) -> dict:
    """The relabel config's ``grasps`` keys that are set (null: the data set's own value)."""
    return {k: v for k, v in dict(cfg.get("grasps") or {}).items() if v is not None}


def candidate_params(cfg) -> dict:
    """The parameters that decide a scene's grasp candidate list (``grasps`` of the data set's config)."""
    g = cfg.grasps
    return {"n_along": int(g.n_along), "n_angles_unconstrained": int(g.n_angles_unconstrained)}


def _keys(inst: dict) -> list[tuple[float, float, float]]:
    """Each grasp candidate's centre and angle (an upright cylinder's candidates share one centre)."""
    return [(round(g["center_px"][0], 1), round(g["center_px"][1], 1), round(g["angle_rad"], 3)) for g in inst["grasps"]]


def scene_dirs(root: Path, splits) -> list[Path]:
    if splits:
        from datasets.splits import read_split

        return [root / sid for s in splits for sid in read_split(root, s)]
    return sorted(p for p in root.iterdir() if p.is_dir() and p.name.startswith("scene_"))


def run(cfg: DictConfig) -> RelabelStats:
    from tqdm import tqdm

    root = Path(str(cfg.root))
    if not root.is_dir():
        raise FileNotFoundError(
            f"root={root} does not exist; pass a data set written by python -m sim_datagen"
        )
    dirs = scene_dirs(root, cfg.splits)
    shard, n_shards = int(cfg.shard_id), int(cfg.num_shards)
    dirs = [d for i, d in enumerate(dirs) if i % n_shards == shard][: cfg.limit or None]
    rl, stats = Relabeller(root, candidate_overrides(cfg)), RelabelStats()
    bar = tqdm(dirs, desc=f"relabel {root.name}", unit="scene", disable=not cfg.progress)
    for d in bar:
        try:
            rl.relabel(d, float(cfg.max_visible_change), bool(cfg.force), stats)
        except (ValueError, KeyError, OSError, json.JSONDecodeError) as err:
            stats.bad.append(f"{d}: {err}")
        bar.set_postfix(freed=stats.blocked_to_free, bad=len(stats.bad))
    return stats


@hydra.main(version_base="1.3", config_path="../conf", config_name="relabel")
def main(cfg: DictConfig) -> None:
    try:
        stats = run(cfg)
    except (FileNotFoundError, KeyError) as err:
        sys.exit(f"error: {str(err).strip(chr(39))}")
    print(
        f"relabelled {stats.relabelled} of {stats.scenes} scenes ({stats.skipped_current} already at grasp_labels="
        f"{GRASP_LABELS_VERSION}); {stats.grasps} grasps: {stats.blocked_to_free} blocked -> collision-free, "
        f"{stats.free_to_blocked} collision-free -> blocked, {stats.on_top_changed} on_top changed"
        + (f"; {stats.added} candidates added (grasps: {candidate_overrides(cfg)})" if stats.added else "")
    )
    for b in stats.bad:
        print(f"  left as it was: {b}")
    if stats.bad:
        sys.exit(1)


if __name__ == "__main__":
    main()
