"""``python -m evaluation report=seg_ablation [report.quick=true] [report.runs_from=<multirun folder>]``

The paper's ablation (Table 2): YOLOv5, +E-A-SPPFCSPC, +BiFPNC, YOLO-EASB, each trained with the same budget
and the same seeds (``training.train.train`` on configs composed with Hydra's compose API), each best
checkpoint exported and scored on the test split by the segmentation report's path (ONNX + pycocotools).
Prints and writes mean ± sample standard deviation over seeds of mask mAP50, mAP50-95, P and R per variant, and
the per-class mAP50 table in the paper's layout. Whether the paper's ordering holds is computed from the
numbers, never assumed.

Finished runs are reused: ``<report_dir>/runs/<variant>_s<seed>/eval.json`` marks a scored run (rerunning with
the same ``report_dir`` resumes; a run killed mid-training resumes from its ``checkpoints/last.ckpt``; a run that
another live process is training, its ``.lock`` naming that process, is skipped, so several processes can share
the study), and ``report.runs_from`` scores the runs of a Hydra multirun folder
(``python -m training -m model=yolo_easb model.net.spp=sppf,e_a_sppfcspc model.net.neck=fpn_pan,bifpnc seed=0,1``)
without training anything.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
from omegaconf import DictConfig, OmegaConf, open_dict

from datasets.errors import ConfigError, DataError
from datasets.labelme import DEFAULT_CLASS_NAMES
from evaluation.reports.paper_measures import validation_curve
from evaluation.reports.run_lock import run_claimed
from evaluation.reports.segmentation import (
    VARIANT_NAMES,
    _pct,
    evaluate_onnx,
    export_checkpoint,
    input_hw,
    load_split,
    paper_table,
    write_atomic,
)

PAPER_ORDER = [
    "YOLO-EASB",
    "YOLOv5+E-A-SPPFCSPC",
    "YOLOv5+BiFPNC",
    "YOLOv5",
]  # by the paper's mAP50 (Table 2)
METRICS = ("map50", "map", "precision", "recall")
CONF_DIR = Path(__file__).resolve().parents[2] / "conf"


def slug(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9]+", "_", name).strip("_").lower()


def best_checkpoint(run_dir: Path) -> Path:
    ckpts = sorted((run_dir / "checkpoints").glob("best-*.ckpt"))
    if not ckpts:
        last = run_dir / "checkpoints" / "last.ckpt"
        if last.exists():
            return last
        raise DataError(
            f"{run_dir}: no checkpoints/best-*.ckpt or last.ckpt; the run did not finish an epoch"
        )
    return ckpts[-1]


def compose_train_cfg(overrides: list[str], run_dir: Path) -> DictConfig:
    """conf/train.yaml composed with ``overrides``, its Hydra node pointing at ``run_dir``."""
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    if GlobalHydra.instance().is_initialized():
        cfg = compose("train", overrides=overrides, return_hydra_config=True)
    else:  # called outside `python -m evaluation`
        with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
            cfg = compose("train", overrides=overrides, return_hydra_config=True)
    with open_dict(cfg):
        cfg.hydra.runtime.output_dir = str(run_dir)
        cfg.hydra.job.name = "train"
    return cfg


def train_run(overrides: list[str], run_dir: Path) -> Path:
    """Train one variant/seed into ``run_dir`` with training.train.train; return its best checkpoint."""
    from hydra.core.hydra_config import HydraConfig

    from training.train import train

    previous = HydraConfig.instance().cfg
    run_dir.mkdir(parents=True, exist_ok=True)
    cfg = compose_train_cfg(overrides, run_dir)
    HydraConfig.instance().set_config(cfg)  # ${hydra:...} interpolations of train.yaml resolve to this run
    try:
        (run_dir / ".hydra").mkdir(exist_ok=True)
        job_cfg = OmegaConf.masked_copy(cfg, [k for k in cfg if k != "hydra"])
        OmegaConf.save(job_cfg, run_dir / ".hydra" / "config.yaml", resolve=True)
        (run_dir / ".hydra" / "overrides.yaml").write_text("\n".join(f"- {o}" for o in overrides) + "\n")
        with open_dict(cfg):
            del cfg["hydra"]
        train(cfg)
    finally:
        if previous is not None:
            HydraConfig.instance().set_config(previous)
    return best_checkpoint(run_dir)


def resume_override(run_dir: Path) -> list[str]:
    """``ckpt_path=<run_dir>/checkpoints/last.ckpt`` when a killed run left one (the run resumes), else []."""
    last = run_dir / "checkpoints" / "last.ckpt"
    if last.is_file():
        print(f"   resuming from {last}")
        return [f"ckpt_path={last}"]
    return []


def finished_runs(folder: Path) -> list[tuple[str, int, Path]]:
    """(variant, seed, run dir) of every Hydra run under ``folder`` whose config names a known variant."""
    out = []
    for cfg_file in sorted(folder.glob("**/.hydra/config.yaml")):
        run_cfg = OmegaConf.load(cfg_file)
        net = OmegaConf.select(run_cfg, "model.net") or {}
        name = VARIANT_NAMES.get((net.get("spp"), net.get("neck")))
        if name is not None:
            out.append((name, int(run_cfg.get("seed", 0)), cfg_file.parent.parent))
    if not out:
        raise DataError(
            f"report.runs_from={folder}: no Hydra runs (.hydra/config.yaml) of the 4 ablation variants"
        )
    return out


def aggregate(per_run: dict[str, list[dict]]) -> dict[str, dict]:
    """Per variant: mean, sample s.d. (0 for one seed) and values of each metric and of per-class mAP50."""
    out = {}
    for name, runs in per_run.items():
        agg = {"n": len(runs), "seeds": [r["seed"] for r in runs]}
        for key in METRICS:
            vals = np.array([r[key] for r in runs], float)
            agg[key] = {"mean": float(vals.mean()), "sd": float(vals.std(ddof=1)) if len(vals) > 1 else 0.0}
            agg[key]["values"] = vals.tolist()
        pc = np.array([r["per_class_map50"] for r in runs], float)
        agg["per_class_map50"] = np.nanmean(pc, 0).tolist() if len(pc) else []
        agg["class_names"] = runs[0]["class_names"]
        out[name] = agg
    return out


def ordering_note(agg: dict[str, dict]) -> str:
    """What the measured means say about the paper's ordering, and whether gaps exceed the seed spread."""
    names = [n for n in PAPER_ORDER if n in agg]
    mean = {n: agg[n]["map50"]["mean"] for n in names}
    measured = sorted(names, key=lambda n: -mean[n])
    ties = [(a, b) for a, b in zip(measured, measured[1:]) if abs(mean[a] - mean[b]) < 5e-4]
    lines = [
        "Measured order by mean mask mAP50: "
        + " > ".join(f"{n} ({100 * mean[n]:.1f})" for n in measured)
        + (f"; tied (within 0.05 points): {', '.join(f'{a} = {b}' for a, b in ties)}" if ties else "")
        + ".",
    ]
    # the paper says a > b for a before b in PAPER_ORDER; reversed where b measured higher by more than a tie
    reversed_pairs = [
        (a, b) for i, a in enumerate(names) for b in names[i + 1 :] if mean[b] - mean[a] >= 5e-4
    ]
    paper = f"Paper's order (Table 2): {' > '.join(names)}; "
    if reversed_pairs:
        pairs = ", ".join(f"{b} > {a}" for a, b in reversed_pairs)
        lines.append(paper + f"the measured order does **not** match it ({pairs}).")
    elif ties:
        lines.append(paper + "nothing measured contradicts it, but the ties leave it not shown.")
    else:
        lines.append(paper + "the measured order matches it.")
    if "YOLOv5" in agg:
        base = agg["YOLOv5"]
        for n in names:
            if n == "YOLOv5":
                continue
            gap = mean[n] - mean["YOLOv5"]
            spread = max(agg[n]["map50"]["sd"], base["map50"]["sd"])
            if min(agg[n]["n"], base["n"]) < 2:
                verdict = "one seed, so no spread to compare with"
            elif abs(gap) > 2 * spread:
                verdict = f"more than twice the larger seed s.d. ({100 * spread:.1f})"
            else:
                verdict = f"within twice the larger seed s.d. ({100 * spread:.1f}): not a measured difference"
            lines.append(f"{n} vs YOLOv5: {100 * gap:+.1f} mAP50 points, {verdict}.")
    return "\n".join(f"- {line}" for line in lines)


def render(agg: dict[str, dict], rc: DictConfig, budget: list[str], n_images: int) -> str:
    pm = lambda d: f"{_pct(d['mean'])} ± {_pct(d['sd'])}"  # noqa: E731
    rows = [
        {
            "name": n,
            "class_names": a["class_names"],
            "per_class_map50": a["per_class_map50"],
            "precision": a["precision"]["mean"],
            "recall": a["recall"]["mean"],
        }
        for n, a in agg.items()
    ]
    lines = [
        "# Segmentation ablation (paper Table 2)",
        "",
        f"Budget (the same for every variant): `{' '.join(budget)}`; seeds {list(rc.seeds)}. "
        f"Scored on the {rc.eval.split} split of `{rc.eval.data_root}` ({n_images} images) through the exported ONNX "
        f"(pycocotools COCOeval segm; P and R at confidence {rc.eval.pr_conf}, matching at mask IoU 0.5).",
        "",
        "**Mean ± s.d. over seeds (%)**",
        "",
        "| Models | mask mAP50 | mask mAP50-95 | Precision | Recall | seeds |",
        "|---|---:|---:|---:|---:|---|",
    ]
    for n, a in agg.items():
        lines.append(
            f"| {n} | {pm(a['map50'])} | {pm(a['map'])} | {pm(a['precision'])} | {pm(a['recall'])} | {a['seeds']} |"
        )
    lines += [
        "",
        paper_table(rows, "per_class_map50", "Mask mAP50/% per class, mean over seeds (paper's layout)"),
        "",
    ]
    lines += [
        "**Ordering**",
        "",
        ordering_note(agg),
        "",
        "**Per run**",
        "",
        "| Models | seed | mAP50 | mAP50-95 | P | R |",
    ]
    lines.append("|---|---:|---:|---:|---:|---:|")
    for n, a in agg.items():
        for i, s in enumerate(a["seeds"]):
            vals = " | ".join(_pct(a[k]["values"][i]) for k in METRICS)
            lines.append(f"| {n} | {s} | {vals} |")
    return "\n".join(lines) + "\n"


def score_run(name: str, seed: int, ckpt: Path, samples: list, rc: DictConfig, cache: Path) -> dict:
    if cache.exists():
        return json.loads(cache.read_text())
    onnx_path = export_checkpoint(ckpt, cache.parent / "onnx", input_hw(rc.eval.imgsz))
    metrics, _ = evaluate_onnx(onnx_path, samples, rc.eval)
    row = {k: metrics[k] for k in (*METRICS, "per_class_map50", "per_class_map", "class_names", "conf")}
    # the run's validation curve goes with its scores: git keeps eval.json, not the run folder (.gitignore)
    row.update(variant=name, seed=seed, checkpoint=str(ckpt), val_curve=validation_curve(Path(ckpt).parent.parent))
    cache.parent.mkdir(parents=True, exist_ok=True)
    write_atomic(cache, json.dumps(row, indent=2))
    print(
        f"{name} seed {seed}: mAP50 {row['map50']:.4f} mAP50-95 {row['map']:.4f} P {row['precision']:.4f} R {row['recall']:.4f}"
    )
    return row


def run(cfg: DictConfig) -> Path:
    rc = cfg.report
    report_dir = Path(str(cfg.report_dir))
    report_dir.mkdir(parents=True, exist_ok=True)
    budget = [str(b) for b in (rc.quick_budget if rc.quick else rc.budget)]
    if len(rc.seeds) < 1 or not rc.variants:
        raise ConfigError(
            "report.seeds and report.variants must be non-empty (the paper's 4 variants, >= 2 seeds)"
        )
    only = [str(n) for n in rc.get("only") or []]
    unknown = [n for n in only if n not in rc.variants]
    if unknown:
        raise ConfigError(f"report.only: {unknown} not among report.variants {list(rc.variants)}")
    class_names = [str(c) for c in rc.eval.get("classes") or DEFAULT_CLASS_NAMES]
    samples, bad = load_split(rc.eval, class_names)
    if not samples:
        raise DataError(f"none of the {len(bad)} {rc.eval.split} files of {rc.eval.data_root} loaded")
    per_run: dict[str, list[dict]] = {}
    from datasets.seg_data import SegDataModule

    SegDataModule.keep_decoded = True  # every run trains on the same scenes: decode them once
    if rc.runs_from:
        for name, seed, run_dir in finished_runs(Path(str(rc.runs_from))):
            cache = report_dir / "runs" / f"{slug(name)}_s{seed}" / "eval.json"
            per_run.setdefault(name, []).append(
                score_run(name, seed, best_checkpoint(run_dir), samples, rc, cache)
            )
    else:
        for name, overrides in rc.variants.items():
            if only and name not in only:
                continue
            for seed in rc.seeds:
                run_dir = report_dir / "runs" / f"{slug(name)}_s{seed}"
                cache = run_dir / "eval.json"
                if cache.exists():
                    ckpt = Path(json.loads(cache.read_text())["checkpoint"])
                    per_run.setdefault(name, []).append(score_run(name, int(seed), ckpt, samples, rc, cache))
                    continue
                with run_claimed(run_dir) as mine:
                    if not mine:
                        continue
                    print(f"== training {name} seed {seed} -> {run_dir}")
                    same_data = [f"data.root={rc.eval.data_root}"]  # train on the data set that is scored
                    threads = [f"torch_threads={cfg.torch_threads}"] if cfg.get("torch_threads") else []
                    resume = resume_override(run_dir)
                    ckpt = train_run(
                        [*map(str, overrides), *budget, *same_data, *threads, f"seed={seed}", "test=false", *resume],
                        run_dir,
                    )
                    per_run.setdefault(name, []).append(score_run(name, int(seed), ckpt, samples, rc, cache))
    order = [n for n in rc.variants if n in per_run] + [n for n in per_run if n not in rc.variants]
    agg = aggregate({n: per_run[n] for n in order})
    from evaluation.reports.paper_measures import curve_status, render_curves

    tol = float(rc.get("flat_tol", 0.005))
    curves = curve_status([Path(r["checkpoint"]).parent.parent for n in order for r in per_run[n]], tol)
    md = render(agg, rc, budget, len(samples)) + "\n" + render_curves(curves, tol)
    write_atomic(report_dir / "seg_ablation.json",
                 json.dumps({"aggregate": agg, "runs": per_run, "curves": curves}, indent=2))  # fmt: skip
    write_atomic(report_dir / "seg_ablation.md", md)
    print(md)
    return report_dir / "seg_ablation.md"
