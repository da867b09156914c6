"""``python -m evaluation report=framework`` -- the paper's Table 4: the multi-stage framework per frame.

Each row is a pipeline of ``conf/pipeline/`` run by ``inference.pipeline.Pipeline`` itself (the stages
``python -m inference`` deploys: super-resolution, YOLO-EASB, the grasp score selection, IAFFGA-Net on the
isolated target crop or the letterboxed scene, the 3-D pose and the tray-wall check) on every test scene, fed by
a camera that replays the scene's rgb.png / depth.png / meta.json camera:

- ``grasp_only``: IAFFGA alone on the letterboxed full scene (the detector's best grasp);
- ``no_sr``: YOLO-EASB -> selection -> target crop -> IAFFGA;
- ``paper``: SRCNN on the whole frame (the x2-downscaled stream -> 640x480) -> YOLO-EASB -> ... (the paper's);
- ``sr_crop``: segmentation on the bicubic frame; SRCNN on the target's low-res crop.

**Accuracy** (``judge_pick``): the pipeline's chosen grasp on its chosen target is correct when the rectangle
metric (``evaluation.grasp_metrics.rectangle_correct``: angle <= 30 deg, IoU > 0.25) accepts it against the
positive rectangles of the drug the target is: the ground-truth drug whose visible mask has the largest IoU with
the selected mask (>= ``match_iou``), or, with segmentation off, the drug under the grasp centre. A frame without
a grasp, a selected mask that is no drug, or a drug with no positive rectangle counts as a miss; the denominator
is every test scene. **Time per frame**: wall ms per stage (median / p95) on ``threads`` onnxruntime threads.

Per-scene results are cached in ``<report_dir>/<pipeline>.jsonl``: a re-run resumes, and redoes the lines judged
against other grasp labels, with other model cards (``card_signature``) or under other pipeline settings
(``pipeline_signature``).
"""

from __future__ import annotations

import hashlib
import json
import time
from pathlib import Path

import numpy as np
from omegaconf import DictConfig, OmegaConf
from tqdm import tqdm

from datasets.errors import ConfigError, DataError
from datasets.grasp_data import read_depth_m
from datasets.scene_io import grasp_labels_version
from datasets.splits import read_split
from evaluation.grasp_metrics import rectangle_correct
from evaluation.reports.grasp import as_rect, iter_scenes, write_atomic

CONF_DIR = Path(__file__).resolve().parents[2] / "conf"
STAGES = ("sr", "segmentation", "selection", "grasp", "pose")
MODEL_KEYS = {"segmenter": "yolo_easb.json", "grasp": "iaffga.json", "sr": "srcnn.json"}


def compose(config_name: str, overrides: list[str]) -> DictConfig:
    """``conf/<config_name>.yaml`` composed with ``overrides`` (inside ``python -m evaluation`` or outside it)."""
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    if GlobalHydra.instance().is_initialized():
        return hydra_compose(config_name, overrides=overrides)
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        return hydra_compose(config_name, overrides=overrides)


def resolve_models_dir(explicit) -> str:
    """``explicit`` when given, else the runtime's folder (``inference.model_dir``: models/ when it holds every
    card, else the shipped weights/), else ``models``."""
    if explicit not in (None, ""):
        return str(explicit)
    try:
        from inference.model_dir import DEFAULT_CARDS
        from inference.model_dir import resolve_models_dir as resolve
    except ImportError:
        return "models"
    return str(resolve(None, list(DEFAULT_CARDS.values())).path)


class ReplayCamera:
    """The ``Camera`` protocol over one stored scene."""

    def __init__(self, frame):
        self.frame = frame

    def capture(self):
        return self.frame


def row_spec(row) -> tuple[str, dict]:
    """(pipeline name, model overrides) of a ``report.rows`` value: a pipeline name or {pipeline, models}."""
    if isinstance(row, str):
        return row, {}
    if "pipeline" not in row:
        raise ConfigError(f"report.rows: {dict(row)} needs a `pipeline` (a conf/pipeline name)")
    return str(row["pipeline"]), {k: str(v) for k, v in dict(row.get("models") or {}).items() if v}


def needed_models(pipeline_name: str, rc, row_models: dict | None = None) -> dict[str, Path]:
    """The model cards a row needs: {role: card path}, from ``rc.models_dir``; the names of the pipeline's own
    ``models`` (e.g. ``grasp_only``: the scene-trained ``iaffga_scene.json``), then ``rc.models``, then the row's."""
    cfg = compose("infer", [f"pipeline={pipeline_name}"]).pipeline
    stages = cfg.get("stages") or {}
    where = (stages.get("sr") or {}).get("where", "off")
    need = {"grasp"}
    if stages.get("segmentation", True):
        need.add("segmenter")
    if where not in (False, None, "off"):
        need.add("sr")
    root = Path(resolve_models_dir(rc.models_dir))
    own = {k: str(v) for k, v in dict(cfg.get("models") or {}).items() if k in MODEL_KEYS and v}  # the pipeline's
    names = {**MODEL_KEYS, **own, **dict(rc.get("models") or {}), **(row_models or {})}
    return {k: _card_path(root, names[k]) for k in sorted(need)}


def _card_path(root: Path, name: str) -> Path:
    """``name`` as given when absolute; else in ``root``, or, when ``root`` lacks it, in the shipped ``weights/``
    (a row's extra card, e.g. the scene-trained ``iaffga_scene.json``, beside a user's own three models)."""
    if Path(name).is_absolute():
        return Path(name)
    if not (root / name).is_file():
        try:
            from inference.model_dir import SHIPPED_DIR
        except ImportError:
            return root / name
        if (SHIPPED_DIR / name).is_file():
            return SHIPPED_DIR / name
    return root / name


def card_signature(cards: dict[str, Path]) -> dict[str, str]:
    """{role: "<card file name>:<sha1 of the card, 12 hex>"}: which models judged a cached Table 4 line (a card is
    rewritten by every export, so a retrained or swapped model changes it)."""
    return {k: f"{p.name}:{hashlib.sha1(p.read_bytes()).hexdigest()[:12]}" for k, p in sorted(cards.items())}


def pipeline_signature(pipeline_name: str, overrides=()) -> str:
    """The signature "<pipeline>:<sha1 of its composed settings, 12 hex>" (the model names left out: ``card_signature`` covers
    them): a cached Table 4 line judged under other pipeline settings (a changed default) is redone."""
    cfg = compose("infer", [f"pipeline={pipeline_name}", "perception=learned", *overrides]).pipeline  # as run
    cfg = OmegaConf.to_container(cfg, resolve=True)
    cfg.pop("models", None)
    return f"{pipeline_name}:{hashlib.sha1(json.dumps(cfg, sort_keys=True).encode()).hexdigest()[:12]}"


def card_form(card: Path) -> str:
    """The grasp card's input form (crop | scene; "?" when the card cannot say)."""
    try:
        return str(json.loads(card.read_text()).get("input", {}).get("form", "?"))
    except (OSError, ValueError, AttributeError):
        return "?"


def missing_models(rc) -> list[str]:
    """Every model card a configured row needs that does not exist (empty: all there)."""
    out = []
    for row in rc.rows.values():
        pipe_name, row_models = row_spec(row)
        for role, card in needed_models(pipe_name, rc, row_models).items():
            if not card.is_file() and f"{role}: {card}" not in out:
                out.append(f"{role}: {card}")
    return out


def _overrides(rc) -> list[str]:
    """``report.pipeline_overrides``: the Hydra overrides every row's pipeline is composed with."""
    return [str(o) for o in (rc.get("pipeline_overrides") or [])]


def build_pipeline(pipeline_name: str, rc, row_models: dict | None = None):
    """A learned-perception ``Pipeline`` of ``conf/pipeline/<pipeline_name>.yaml`` without a robot."""
    from inference.pipeline import Pipeline
    from sim_datagen.catalog import load_catalog

    cfg = compose("infer", [f"pipeline={pipeline_name}", "perception=learned", *_overrides(rc)])
    pcfg = OmegaConf.to_container(cfg.pipeline, resolve=True)
    pcfg["perception"] = "learned"
    cards = needed_models(pipeline_name, rc, row_models)
    pcfg["models"] = {"dir": resolve_models_dir(rc.models_dir), "threads": int(rc.threads),
                      **{k: str(cards.get(k, "")) or None for k in MODEL_KEYS}}  # fmt: skip
    pcfg.setdefault("grasp", {})["tray_size_m"] = list(cfg.sim.tray_size_m)
    catalog = Path(str(rc.data_root)) / "catalog.yaml"
    specs = load_catalog(catalog if catalog.is_file() else cfg.sim.get("catalog"))
    return Pipeline(pcfg, ReplayCamera(None), robot=None, motion=None, catalog=specs)


def mask_iou(a: np.ndarray, b: np.ndarray) -> float:
    union = np.count_nonzero(a | b)
    return np.count_nonzero(a & b) / union if union else 0.0


def judge_pick(targets: list, mask: np.ndarray | None, grasp, match_iou: float = 0.5) -> dict:
    """The verdict on one frame's pick. ``targets``: the scene's ground-truth drugs (``.mask``, ``.positives``,
    ``.group_id``, ``.cls``); ``mask``: the selected instance's mask (None: segmentation off); ``grasp``: the
    chosen ``Grasp2D`` (None: the pipeline found none). Outcome: correct | rect_miss | no_positive |
    wrong_target | off_drug | no_grasp."""
    if grasp is None:
        return {"correct": False, "outcome": "no_grasp"}
    rect = as_rect(grasp)
    if mask is None:
        h, w = targets[0].mask.shape if targets else (0, 0)
        u = int(np.clip(round(rect.cx), 0, max(w - 1, 0)))
        v = int(np.clip(round(rect.cy), 0, max(h - 1, 0)))
        hit = [t for t in targets if t.mask[v, u]]
        if not hit:
            return {"correct": False, "outcome": "off_drug"}
        gt, iou = hit[0], None
    else:
        ious = [mask_iou(mask, t.mask) for t in targets]
        if not ious or max(ious) < match_iou:
            return {"correct": False, "outcome": "wrong_target", "mask_iou": max(ious, default=0.0)}
        k = int(np.argmax(ious))
        gt, iou = targets[k], ious[k]
    rec = {"gt_group": int(gt.group_id), "gt_class": gt.cls, "mask_iou": iou}
    if not gt.positives:
        return rec | {"correct": False, "outcome": "no_positive"}
    ok = bool(rectangle_correct(rect, gt.positives))
    return rec | {"correct": ok, "outcome": "correct" if ok else "rect_miss"}


def _labels_version(scene_dir: Path) -> int | None:
    """``grasp_labels_version`` of the scene's meta.json; None when it cannot be read (the scene is redone)."""
    try:
        return grasp_labels_version(json.loads((scene_dir / "meta.json").read_text()))
    except (OSError, ValueError, AttributeError):
        return None


def run_row(pipe, scenes, rc, cache: Path, desc: str, models: dict[str, str] | None = None) -> list[dict]:
    """One record per scene (cached lines reused), the pick judged and the stage timings. ``models``: the row's
    ``card_signature``; a cached line judged with other models (or with none recorded) is redone."""
    from inference.camera import Frame
    from inference.pipeline import NothingFound

    root = Path(str(rc.data_root))
    done = {}
    if cache.is_file():
        for line in cache.read_text().splitlines():
            try:
                r = json.loads(line)
                done[r["scene"]] = r
            except (json.JSONDecodeError, KeyError):
                continue  # a line cut by a kill: that scene is redone
    # a line judged against other grasp labels (the set relabelled since: python -m sim_datagen.relabel) is redone
    done = {k: r for k, r in done.items() if r.get("grasp_labels", 1) == _labels_version(root / k)}
    if models is not None:  # ... and so is a line of other models (a retrained or swapped card)
        done = {k: r for k, r in done.items() if r.get("models") == models}
    todo = [s for s in scenes if s not in done]
    with open(cache, "a") as fh:
        for st in tqdm(iter_scenes(root, rc.split, ids=todo), total=len(todo), desc=desc, unit="scene",
                       disable=None):  # fmt: skip
            meta = json.loads((st.scene_dir / "meta.json").read_text())
            cam = meta["camera"]
            depth = read_depth_m(st.scene_dir / "depth.png", st.rgb.shape[:2])
            frame = Frame(st.rgb, depth, np.asarray(cam["K"], float), np.asarray(cam["T_world_cam"], float))
            pipe.camera = ReplayCamera(frame)
            t0 = time.perf_counter()
            rec = {"scene": st.scene_dir.name, "grasp_labels": grasp_labels_version(meta)}
            if models is not None:
                rec["models"] = models
            timings: dict[str, float] = {}
            p = None
            try:
                p = pipe.perceive()
                timings = dict(p.timings_ms)
                target, t2 = pipe.choose_target(p)
                timings |= t2
                mask, grasp = (None if target.instance is None else target.instance.mask), target.grasp2d
                rec["class"] = None if target.instance is None else target.instance.class_name
            except NothingFound as err:
                mask, grasp = None, None
                rec["reason"] = str(err)[:300]
            rec["total_ms"] = (time.perf_counter() - t0) * 1e3 - timings.get("capture", 0.0)
            rec["timings_ms"] = {k: v for k, v in timings.items() if k != "capture"}
            rec |= judge_pick(st.targets, mask, grasp, float(rc.match_iou))
            if p is not None:  # the detector's top-1 on the top-ranked target, before the 3-D checks (not timed)
                top_mask, top = top1_before_checks(pipe, p)
                rec["top1_outcome"] = judge_pick(st.targets, top_mask, top, float(rc.match_iou))["outcome"]
            else:
                rec["top1_outcome"] = "no_grasp"
            if grasp is not None:
                rec["grasp"] = {"center_px": list(map(float, grasp.center_px)), "angle_rad": float(grasp.angle_rad),
                                "width_px": float(grasp.width_px)}  # fmt: skip
            fh.write(json.dumps(rec) + "\n")
            fh.flush()
            done[rec["scene"]] = rec
    return [done[s] for s in scenes]


def top1_before_checks(pipe, p):
    """(mask, grasp) of the detector's best grasp on the top-ranked instance (the scene with segmentation off),
    before the 3-D pose and tray-wall checks: what the rectangle metric alone says of the detector."""
    inst = p.instances[p.ranking[0]] if p.instances and p.ranking else None
    if p.instances and inst is None:
        return None, None
    grasps = pipe._grasps_on(p, inst)
    return (None if inst is None else inst.mask), (grasps[0] if grasps else None)


def summarise_row(records: list[dict]) -> dict:
    n = len(records)
    outcomes: dict[str, int] = {}
    for r in records:
        outcomes[r["outcome"]] = outcomes.get(r["outcome"], 0) + 1
    stage = {}
    for s in STAGES:
        v = [r["timings_ms"][s] for r in records if s in r.get("timings_ms", {})]
        if v:
            stage[s] = {"median_ms": float(np.median(v)), "p95_ms": float(np.percentile(v, 95))}
    tot = [r["total_ms"] for r in records]
    top1 = sum(r.get("top1_outcome") == "correct" for r in records)
    return {"n": n, "correct": outcomes.get("correct", 0), "acc": outcomes.get("correct", 0) / max(n, 1),
            "acc_top1": top1 / max(n, 1),
            "outcomes": outcomes, "stages": stage,
            "total_ms": {"median": float(np.median(tot)), "p95": float(np.percentile(tot, 95))} if tot else {}}  # fmt: skip


def render(rows: dict[str, dict], rc, n_scenes: int) -> str:
    lines = [
        "# Multi-stage framework (paper Table 4)",
        "",
        f"{n_scenes} {rc.split} scenes of `{rc.data_root}`, models of `{resolve_models_dir(rc.models_dir)}`, onnxruntime on {rc.threads} "
        "threads. Accuracy: the chosen grasp on the chosen target correct by the rectangle metric against that "
        "drug's positive rectangles; every scene counts (no grasp = miss). Time: wall per frame from the frame to "
        "the 3-D grasp (capture excluded), median / p95. *Predict* judges the grasp the pipeline would execute (the "
        "first of its ranked targets and top-k grasps that passes the 3-D pose, stroke and tray-wall checks); "
        "*top-1 before the 3-D checks* judges the detector's best grasp on the top-ranked target (the rectangle "
        "metric alone). IAFFGA alone runs its grasp net on the letterboxed scene: the shipped `iaffga_scene` is "
        "the same recipe trained on that form (`data.form=scene`); a net trained on target crops (`data.form=crop`) "
        "sees drugs at half their crop scale there (the models table below names each row's cards and the form "
        "its grasp net was trained on)." + (f" Every row's pipeline composed with `{' '.join(_overrides(rc))}`"
                                            " (report.pipeline_overrides)." if _overrides(rc) else ""),
        "",
        "| Method | pipeline | Predict (%) | correct / scenes | top-1 before the 3-D checks (%) | time / s (median) "
        "| p95 / s |",
        "|---|---|---:|---:|---:|---:|---:|",
    ]
    for name, r in rows.items():
        t = r["summary"]["total_ms"]
        lines.append(f"| {name} | `{r['pipeline']}` | {100 * r['summary']['acc']:.1f} | {r['summary']['correct']} / "
                     f"{r['summary']['n']} | {100 * r['summary'].get('acc_top1', float('nan')):.1f} | "
                     f"{t.get('median', float('nan')) / 1e3:.3f} | "
                     f"{t.get('p95', float('nan')) / 1e3:.3f} |")  # fmt: skip
    lines += ["", "**Outcomes per frame**", "", "| Method | " + " | ".join(OUTCOMES) + " |",
              "|---" * (len(OUTCOMES) + 1) + "|"]  # fmt: skip
    for name, r in rows.items():
        o = r["summary"]["outcomes"]
        lines.append(f"| {name} | " + " | ".join(str(o.get(k, 0)) for k in OUTCOMES) + " |")
    lines += ["", "**Models per row** (card files; the grasp net's training input form)", "",
              "| Method | segmenter | grasp (form) | sr |", "|---|---|---|---|"]  # fmt: skip
    for name, r in rows.items():
        names = {k: f"`{Path(v).name}`" for k, v in r.get("models", {}).items()}
        lines.append(f"| {name} | {names.get('segmenter', '-')} | {names.get('grasp', '-')} "
                     f"({r.get('grasp_form', '?')}) | {names.get('sr', '-')} |")  # fmt: skip
    lines += ["", "**Per-stage wall ms (median / p95)**", "", "| Method | " + " | ".join(STAGES) + " |",
              "|---" * (len(STAGES) + 1) + "|"]  # fmt: skip
    for name, r in rows.items():
        st = r["summary"]["stages"]
        cells = [f"{st[s]['median_ms']:.1f} / {st[s]['p95_ms']:.1f}" if s in st else "-" for s in STAGES]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


OUTCOMES = ("correct", "rect_miss", "no_positive", "wrong_target", "off_drug", "no_grasp")


def figure(rows: dict[str, dict], path: Path) -> Path:
    """Accuracy per row (left) and the median wall ms per stage, stacked (right)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(rows)
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 0.6 * len(names) + 1.8))
    acc = [100 * rows[n]["summary"]["acc"] for n in names]
    a.barh(names, acc, color="tab:green")
    a.set_xlim(0, 100)
    a.set_xlabel("accuracy (%)")
    a.invert_yaxis()
    for i, v in enumerate(acc):
        a.text(v + 1, i, f"{v:.1f}", va="center")
    left = np.zeros(len(names))
    for s in STAGES:
        ms = np.array([rows[n]["summary"]["stages"].get(s, {}).get("median_ms", 0.0) for n in names])
        b.barh(names, ms, left=left, label=s)
        left += ms
    b.set_xlabel("median wall ms per stage")
    b.set_yticks([])
    b.invert_yaxis()
    b.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    fig.suptitle("Table 4: the multi-stage framework per frame")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def run(cfg: DictConfig) -> Path:
    import cv2

    rc = cfg.report
    out = Path(str(cfg.report_dir))
    out.mkdir(parents=True, exist_ok=True)
    cv2.setNumThreads(int(rc.threads))
    root = Path(str(rc.data_root))
    if not (root / "splits" / f"{rc.split}.txt").is_file():
        raise DataError(f"report.data_root={root}: no splits/{rc.split}.txt (generate it with python -m sim_datagen)")
    if not rc.rows:
        raise ConfigError("report.rows is empty: name at least one conf/pipeline row")
    missing = missing_models(rc)
    if missing:
        raise FileNotFoundError(
            f"report=framework: model card(s) not found: {', '.join(missing)}; export them with `python -m "
            "training.export checkpoint=<best.ckpt> out=<report.models_dir>` or set report.models_dir"
        )
    scenes = read_split(root, rc.split)[: rc.limit_scenes or None]
    rows = {}
    for name, row in rc.rows.items():
        pipe_name, row_models = row_spec(row)
        pipe = build_pipeline(pipe_name, rc, row_models)
        cards = needed_models(pipe_name, rc, row_models)
        sig = {**card_signature(cards), "pipeline": pipeline_signature(pipe_name, _overrides(rc))}
        records = run_row(pipe, scenes, rc, out / f"{pipe_name}.jsonl", desc=str(name), models=sig)
        rows[str(name)] = {"pipeline": str(pipe_name), "summary": summarise_row(records),
                           "models": {k: str(p) for k, p in cards.items()}, "model_signature": sig,
                           "grasp_form": card_form(cards["grasp"])}  # fmt: skip
        s = rows[str(name)]["summary"]
        print(f"{name}: {100 * s['acc']:.1f} % ({s['correct']}/{s['n']}), {s['total_ms'].get('median', 0):.0f} ms/frame")
    write_atomic(out / "framework.json", json.dumps({"rows": rows, "n_scenes": len(scenes)}, indent=2))
    md = render(rows, rc, len(scenes)) + f"\n![Table 4]({figure(rows, out / 'framework.png').name})\n"
    write_atomic(out / "framework.md", md)
    print(md)
    return out / "framework.md"
