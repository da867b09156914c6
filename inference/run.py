"""``python -m inference``: build the simulated cell, the pipeline and the loop from ``conf/infer.yaml``; run the
episodes (resumable: one JSON line per finished episode, finished seeds are skipped), write the summary."""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

import numpy as np
from omegaconf import DictConfig, OmegaConf, open_dict

from datasets.errors import ConfigError
from sim_datagen.catalog import load_catalog

from .box_packing import BoxPacker, PackingParams
from .episode import EpisodeRunner
from .faults import FaultInjector
from .model_dir import required_cards, resolve_models_dir
from .motion import MotionParams, MotionPlanner
from .orders import Order
from .pipeline import Pipeline
from .planner.planner import Planner
from .recording import EpisodeRecorder
from .report import read_jsonl, summarise


def _jsonable(x):
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_jsonable(v) for v in x]
    if isinstance(x, float) and not np.isfinite(x):
        return None
    return x


class JsonLines:
    """Append-only JSON lines, flushed per line (a killed run loses at most the line being written)."""

    def __init__(self, path: Path):
        self.path = path
        path.parent.mkdir(parents=True, exist_ok=True)

    def __call__(self, record: dict) -> None:
        with open(self.path, "a") as fh:
            fh.write(json.dumps(_jsonable(record)) + "\n")


def build_planner(cfg, layout) -> Planner:
    node = OmegaConf.create(OmegaConf.to_container(cfg.planner, resolve=True))
    with open_dict(node):
        node.kinematics = {"model": "ur5", "tool_offset": list(layout.tool_offset)}  # one TCP: the cell's
    return Planner.from_config(node)


def build_pipeline(cfg: DictConfig, cell, layout, faults_seed: int = 0) -> Pipeline:
    """The pipeline over ``cell``'s camera and robot (any object with the SimCell interface)."""
    catalog = load_catalog(cfg.sim.get("catalog"))
    planner = build_planner(cfg, layout)
    box = layout.box
    motion = MotionPlanner(
        planner,
        layout.kinematics(),
        layout.T_world_base,
        box.centre_world,
        box_rim_z=float(box.centre_world[2]) + box.wall_height_m,
        floor_z=0.0,
        params=MotionParams.from_config(cfg.pipeline.get("motion")),
        place_height_m=layout.place_height_m,
        tray_rim_z=float(cfg.sim.tray_wall_height_m),
        tray_size_m=list(cfg.sim.tray_size_m),
        box_inner_m=list(box.inner_size_m),
        box_yaw_rad=float(np.deg2rad(box.yaw_deg)),
    )
    packing = PackingParams.from_config(cfg.pipeline.get("box_packing"))
    if packing.enabled:  # the release points and the pile in the box (inference.box_packing)
        motion.packer = BoxPacker(box.centre_world, motion.box_R, list(box.inner_size_m), motion.arrival_direction(),
                                  packing)
    faults = FaultInjector.from_config(OmegaConf.to_container(cfg.faults, resolve=True), seed=faults_seed)
    pcfg = OmegaConf.to_container(cfg.pipeline, resolve=True)
    pcfg["perception"] = str(cfg.perception)
    pcfg.setdefault("grasp", {})["tray_size_m"] = list(cfg.sim.tray_size_m)  # the workspace the fingers must stay in
    models_dir = None
    if pcfg["perception"] == "learned":  # pipeline.models.dir, else models/ when it holds the cards, else weights/
        models = pcfg.setdefault("models", {})
        models_dir = resolve_models_dir(models.get("dir"), required_cards(pcfg))
        if models_dir.source == "none":
            raise ConfigError(
                f"perception=learned: neither models/ nor the shipped weights/ holds {required_cards(pcfg)}; export "
                "yours with `python -m training.export checkpoint=... out=models/`, build weights/ with `make weights`, "
                "pass pipeline.models.dir=..., or run with perception=oracle"
            )
        models["dir"] = str(models_dir.path)
    pipe = Pipeline(
        pcfg,
        cell.camera,
        cell.robot,
        motion,
        catalog,
        ground_truth=cell.ground_truth,
        faults=faults if faults.active else None,
    )
    pipe.models_dir = models_dir
    return pipe


def build(cfg: DictConfig, faults_seed: int = 0):
    """(cell, pipeline, layout) from the config: the simulated cell of ``inference.sim.cell``."""
    from .sim.cell import SimCell

    cell = SimCell.from_config(cfg)
    layout = cell.layout  # conf/robot/ur5.yaml with any `+robot.…` overrides merged: the one the cell is built from
    return cell, build_pipeline(cfg, cell, layout, faults_seed), layout


def load_config(overrides=()) -> DictConfig:
    """``conf/infer.yaml`` composed with Hydra overrides (tests, notebooks)."""
    from hydra import compose, initialize_config_dir

    conf = Path(__file__).resolve().parents[1] / "conf"
    with initialize_config_dir(config_dir=str(conf), version_base="1.3"):
        return compose(config_name="infer", overrides=list(overrides))


RUN_SHAPE_KEYS = ("episodes", "seed", "out", "progress", "record", "strip", "resume", "threads")  # not outcomes


def _flat(d, prefix: str = "") -> dict:
    out = {}
    for k, v in (d or {}).items():
        out |= _flat(v, f"{prefix}{k}.") if isinstance(v, dict) else {f"{prefix}{k}": v}
    return out


def check_resume(out: Path, cfg: DictConfig) -> None:
    """A resumed ``out`` must hold episodes of the same settings: raises ConfigError naming the keys that differ
    from ``out/config.yaml`` (the run-shape keys, e.g. ``episodes`` and ``seed``, may change)."""
    old_file = out / "config.yaml"
    if not (old_file.is_file() and read_jsonl(out / "episodes.jsonl")):
        return
    old = _flat(OmegaConf.to_container(OmegaConf.load(old_file), resolve=False))
    new = _flat(OmegaConf.to_container(cfg, resolve=False))
    differ = sorted(k for k in old.keys() | new.keys() if k.split(".")[0] not in RUN_SHAPE_KEYS
                    and old.get(k) != new.get(k))  # fmt: skip
    if differ:
        shown = ", ".join(f"{k}: {old.get(k)!r} -> {new.get(k)!r}" for k in differ[:5])
        raise ConfigError(
            f"out={out} holds episodes run with other settings ({shown}{', ...' if len(differ) > 5 else ''}); "
            "resuming would mix them: use a new out=, or delete its episodes.jsonl and attempts.jsonl"
        )


def run(cfg: DictConfig) -> Path:
    os.environ.setdefault("OMP_NUM_THREADS", str(cfg.threads))
    import cv2

    cv2.setNumThreads(int(cfg.threads))
    out = Path(cfg.out)
    out.mkdir(parents=True, exist_ok=True)
    if cfg.resume:
        check_resume(out, cfg)
    (out / "config.yaml").write_text(OmegaConf.to_yaml(cfg))
    seeds = [int(cfg.seed) + k for k in range(int(cfg.episodes))]
    done = {e["seed"] for e in read_jsonl(out / "episodes.jsonl")} if cfg.resume else set()
    todo = [s for s in seeds if s not in done]
    if cfg.perception not in ("oracle", "learned"):
        raise ConfigError(f"perception: {cfg.perception!r} is not one of oracle, learned")
    Order.parse(cfg.order, [s.short for s in load_catalog(cfg.sim.get("catalog"))])  # a bad order fails now
    cell, pipe, layout = build(cfg, faults_seed=int(cfg.seed))
    if getattr(pipe, "models_dir", None) is not None:
        print(f"models: {pipe.models_dir.describe()}")
    attempts, episodes = JsonLines(out / "attempts.jsonl"), JsonLines(out / "episodes.jsonl")

    def recorder(seed: int):
        rrd = out / "rrd" / f"episode_{seed:04d}.rrd" if cfg.record else None
        strip = out / f"strip_{seed:04d}.png" if cfg.strip else None
        return EpisodeRecorder(
            rrd,
            clock=lambda: cell.sim_time_s,
            T_world_base=layout.T_world_base,
            kinematics=layout.kinematics(),
            strip_path=strip,
        )

    runner = EpisodeRunner(
        cell, pipe, OmegaConf.to_container(cfg, resolve=True), log=attempts, recorder_factory=recorder
    )
    classes = list(cfg.classes) if cfg.classes else None
    bar = None
    if cfg.progress and todo:
        from tqdm import tqdm

        bar = tqdm(total=len(todo), desc="episodes", unit="ep")
    t0 = time.perf_counter()
    for seed in todo:
        if pipe.faults is not None:
            pipe.faults.rng = np.random.default_rng([int(seed), 7919])  # per-episode stream: resumable
        res = runner.run(seed, order_text=cfg.order, classes=classes)
        rec = {
            "type": "episode",
            **res.__dict__,
            "success_rate": res.success_rate,
            "declutter_rate": res.declutter_rate,
        }
        episodes(rec)
        if bar is not None:
            bar.update(1)
            bar.set_postfix_str(
                f"seed {seed}: {res.successes}/{res.attempts} ok, {res.removed}/{res.n_objects} "
                f"removed, {res.end}, {res.sim_time_s:.0f} sim s"
            )
    if bar is not None:
        bar.close()
    names = [s.short for s in load_catalog(cfg.sim.get("catalog"))]
    md = summarise(out, names, title=f"PharmaGrasp pick-and-place, perception={cfg.perception}")
    tmp = out / "summary.md.tmp"
    tmp.write_text(md)
    tmp.replace(out / "summary.md")
    print(md)
    print(
        f"summary: {out / 'summary.md'} ({time.perf_counter() - t0:.0f} s wall for {len(todo)} new episodes)"
    )
    rrds = sorted((out / "rrd").glob("*.rrd")) if cfg.record else []
    if rrds:
        print(f"rerun recording: {rrds[-1]}  (open with: rerun {rrds[-1]})")
    strips = sorted(out.glob("strip_*.png")) if cfg.strip else []
    if strips:
        print(f"camera view at each attempt (masks, target, grasp): {strips[-1]}")
    return out
