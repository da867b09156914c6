"""Table 3 of the paper as a study: IAFFGA (focal) / AFFGA (BCE) / GR-ConvNet x seeds at one budget, mean +- s.d.

Each (model, seed) trains into ``<report_dir>/runs/<model>_s<seed>`` with ``training.train.train`` on configs
composed from conf/train.yaml (``evaluation.reports.seg_ablation.train_run``), then its best checkpoint is
exported and scored like the main model: rectangle metric on the test targets, fps, physical trials on a seeded
subset. ``eval.json`` marks a scored run, so a re-run skips it (and several processes can share one report_dir,
one model/seed each, then a last call with all of them aggregates).

``time_configs`` times untrained networks (e.g. the paper's ResNet-101 AFFGA-Net) in onnxruntime, decode included.
"""

from __future__ import annotations

import csv
import json
import time
from pathlib import Path

import numpy as np
from omegaconf import DictConfig, OmegaConf

from datasets.errors import ConfigError
from evaluation.reports.grasp import (
    load_detector,
    physical,
    rect_accuracy,
    score_targets,
    time_detector,
    uptime,
    write_atomic,
)
from evaluation.reports.run_lock import claim_run, release_run, run_claimed


def score_run(cfg: DictConfig, ckpt: Path, run_dir: Path, root: Path) -> dict:
    rc, st = cfg.report, cfg.report.study
    det = load_detector(ckpt, run_dir, "model", int(rc.threads))
    records = score_targets(det, root, rc.split, st.limit_scenes or rc.limit_scenes, f"score {run_dir.name}")
    res = {"checkpoint": str(ckpt), "rect_acc": rect_accuracy(records),
           "n_positive": sum(r["category"] == "positive" for r in records),
           "speed": time_detector(det, root, rc.split, int(st.timing_targets)),
           "val_metrics": det.card.get("metrics", {})}  # fmt: skip
    if st.physical_targets:
        res["physical"] = physical(records, int(st.physical_targets), int(rc.physical.workers), int(cfg.seed))
    return res


def run_study(cfg: DictConfig, out: Path, root: Path) -> dict:
    from datasets.grasp_data import GraspDataModule

    GraspDataModule.keep_loaded = True  # every run trains on the same scenes: load them once
    st = cfg.report.study
    budget = [str(b) for b in st.budget]
    runs: dict[str, list[dict]] = {}
    labels = label_fingerprint(root)
    for model in st.models:
        for seed in st.seeds:
            run_dir = out / "runs" / f"{model}_s{seed}"
            cache = run_dir / "eval.json"
            check_budget(run_dir, budget)
            check_labels(run_dir, labels)
            if cache.exists():
                res = json.loads(cache.read_text())
                if st.physical_targets and stale_trials(res):
                    holder = claim_run(run_dir)
                    if holder:  # another process is at it: this table shows the earlier trials, and says so
                        print(f"== {run_dir}: trialled under other settings, being trialled again by process "
                              f"{holder}; its earlier trials are in this table")
                    else:
                        try:
                            res = trial_again(cfg, run_dir, res, root)
                        finally:
                            release_run(run_dir)
                res["train_min"] = fit_minutes(run_dir, res.get("train_min", float("nan")))
                runs.setdefault(model, []).append(res)
                continue
            with run_claimed(run_dir) as mine:
                if mine:
                    runs.setdefault(model, []).append(train_and_score(cfg, run_dir, model, seed, budget, root, labels))
    if st.get("retime", True):
        retime(cfg, out, root, runs)
    return {"budget": budget, "runs": runs, "aggregate": aggregate(runs)}


def train_and_score(cfg: DictConfig, run_dir: Path, model: str, seed, budget: list[str], root: Path,
                    labels: dict) -> dict:  # fmt: skip
    """Train one study run (or resume it from its last.ckpt), score it, and write its ``eval.json``."""
    from evaluation.reports.seg_ablation import best_checkpoint, resume_override, train_run

    cache = run_dir / "eval.json"
    trained = run_dir / "trained.json"
    if trained.exists():
        info = json.loads(trained.read_text())
    else:
        print(f"== training {model} seed {seed} -> {run_dir}")
        threads = [f"torch_threads={cfg.torch_threads}"] if cfg.get("torch_threads") else []
        t0 = time.time()
        overrides = [f"model={model}", *budget, f"data.root={root}", *threads, f"seed={seed}", "test=false",
                     *resume_override(run_dir)]  # a killed run resumes from its last.ckpt
        ckpt = train_run(overrides, run_dir)
        info = {"checkpoint": str(ckpt), "train_min": fit_minutes(run_dir, (time.time() - t0) / 60),
                "overrides": overrides, "labels": labels,
                "uptime_after": uptime()}  # fmt: skip
        write_atomic(trained, json.dumps(info, indent=2))
    res = {"model": model, "seed": int(seed), **info}
    res |= score_run(cfg, Path(info["checkpoint"]) if info.get("checkpoint") else best_checkpoint(run_dir),
                     run_dir, root)  # fmt: skip
    write_atomic(cache, json.dumps(res, indent=2, default=float))
    return res


def stale_trials(res: dict) -> bool:
    """Whether a scored run's physical trials ran under other settings than the trials run now (``TrialParams``;
    a run scored before the settings were recorded counts as stale)."""
    from evaluation.reports.grasp import trial_params

    phys = res.get("physical")
    return bool(phys) and phys.get("trial_params") != trial_params()


def trial_again(cfg: DictConfig, run_dir: Path, res: dict, root: Path) -> dict:
    """Trial a scored run's picks again under the current trial settings (the same seeded targets, the same
    exported model, so the picks are the same: the rectangle metric is recomputed as a check), keep the
    earlier trials under ``physical_before``, and rewrite its ``eval.json``."""
    from inference.grasp_detector import GraspDetector

    rc, st = cfg.report, cfg.report.study
    det = GraspDetector.from_card(run_dir / "models" / "model.json", threads=int(rc.threads))
    records = score_targets(det, root, rc.split, st.limit_scenes or rc.limit_scenes, f"re-trial {run_dir.name}")
    if abs(rect_accuracy(records) - res["rect_acc"]) > 1e-9:  # the picks should be the ones scored before
        print(f"== WARNING {run_dir}: its exported model now scores {rect_accuracy(records):.4f}, its eval.json "
              f"says {res['rect_acc']:.4f}; the trials below are of today's picks")
    print(f"== {run_dir}: physical trials again, under the current trial settings")
    res = {**res, "physical_before": res.get("physical_before", res["physical"]),
           "physical": physical(records, int(st.physical_targets), int(rc.physical.workers), int(cfg.seed))}
    write_atomic(run_dir / "eval.json", json.dumps(res, indent=2, default=float))
    return res


def retime(cfg: DictConfig, out: Path, root: Path, runs: dict[str, list[dict]]) -> None:
    """Time every run's exported model again, in this process, one after the other (``report.study.retime``):
    the speed a run was scored with was taken beside whatever trained at the time, while a network's speed
    depends on its architecture only. The aggregating call is the last one, when nothing else trains, so its fps
    column is measured on a quiet machine (``uptime`` recorded); each run's own figure stays in its
    ``eval.json``."""
    from inference.grasp_detector import GraspDetector

    rc, st = cfg.report, cfg.report.study
    for model, rs in runs.items():
        for res in rs:
            card = out / "runs" / f"{model}_s{res['seed']}" / "models" / "model.json"
            if not card.is_file():
                continue
            det = GraspDetector.from_card(card, threads=int(rc.threads))
            res["speed_at_scoring"] = res.get("speed_at_scoring", res["speed"])
            res["speed"] = time_detector(det, root, rc.split, int(st.timing_targets))


def check_budget(run_dir: Path, budget: list[str]) -> None:
    """A run trained under another ``report.study.budget`` is not a row of this table: raise, naming
    its folder, rather than average it in."""
    trained = run_dir / "trained.json"
    if not trained.is_file():
        return
    done = set(json.loads(trained.read_text()).get("overrides", []))
    missing = [b for b in budget if b not in done]
    if missing:
        raise ConfigError(f"{run_dir} was trained under another report.study.budget (lacks {missing}): move it "
                          "away, or pass the budget it was trained with")


def label_fingerprint(root: Path) -> dict:
    """Which grasp labels the training split carries: ``{"v<grasp_labels> n_along=<N>": scenes}`` over its
    ``meta.json`` files (``sim_datagen.relabel`` can change both: the rule's version, and denser candidates)."""
    import yaml

    from datasets.splits import read_split

    cfg = yaml.safe_load((root / "datagen_config.yaml").read_text()) if (root / "datagen_config.yaml").is_file() else {}
    default = (cfg or {}).get("grasps", {}).get("n_along", "?")
    counts: dict[str, int] = {}
    for sid in read_split(root, "train"):
        try:
            meta = json.loads((root / sid / "meta.json").read_text())
        except (OSError, ValueError):
            continue  # the data module reports bad scenes
        key = f"v{meta.get('grasp_labels', 1)} n_along={(meta.get('grasp_candidates') or {}).get('n_along', default)}"
        counts[key] = counts.get(key, 0) + 1
    return dict(sorted(counts.items()))


def check_labels(run_dir: Path, labels: dict) -> None:
    """A run trained on other grasp labels than the data set now carries is not a row of this table (a set
    relabelled half-way through the study): raise, naming its folder. Runs that did not record them pass."""
    trained = run_dir / "trained.json"
    if not trained.is_file():
        return
    had = json.loads(trained.read_text()).get("labels")
    if had is not None and set(had) != set(labels):
        raise ConfigError(f"{run_dir} was trained on grasp labels {had}, the data set now holds {labels}: train the "
                          "study again on one label set (move the runs away), or restore the labels it used")


def fit_minutes(run_dir: Path, fallback: float) -> float:
    """The fit's wall minutes: the last ``time/wall_min`` of the run's metrics.csv, which a resumed run
    continues, so a run trained in pieces counts all of them; ``fallback`` where the file has none."""
    path = Path(run_dir) / "metrics.csv"
    if path.exists():
        with path.open(newline="") as f:
            mins = [float(r["time/wall_min"]) for r in csv.DictReader(f) if r.get("time/wall_min")]
        if mins:
            return max(mins)
    return float(fallback)


def _mean_sd(xs: list[float]) -> tuple[float, float]:
    a = np.asarray(xs, float)
    return float(a.mean()), float(a.std(ddof=1)) if len(a) > 1 else float("nan")


def aggregate(runs: dict[str, list[dict]]) -> dict:
    agg = {}
    for model, rs in runs.items():
        row = {"n_seeds": len(rs), "seeds": [r["seed"] for r in rs]}
        row["rect_acc"] = _mean_sd([r["rect_acc"] for r in rs])
        row["fps"] = _mean_sd([r["speed"]["fps_full"] for r in rs])
        row["train_min"] = _mean_sd([r.get("train_min", float("nan")) for r in rs])
        phys = [r["physical"]["positive"] for r in rs if r.get("physical", {}).get("positive")]
        if phys:
            row["physical"] = _mean_sd([p["success_rate"] for p in phys])
            row["disagreement"] = _mean_sd([p["disagreement_rate"] for p in phys])
            row["physical_n"] = [p["n"] for p in phys]
        agg[model] = row
    return agg


def time_configs(configs: DictConfig | dict, out: Path, threads: int, repeats: int) -> dict:
    """onnxruntime ms per 320x320 input (decode included) of untrained networks ``{name: net node}``."""
    import hydra
    import onnxruntime as ort
    import torch

    from inference.grasp_decode import decode
    from training.grasp import AGA_OUTPUTS, GRCONV_OUTPUTS, _Deploy

    res = {}
    for name, node in OmegaConf.to_container(configs, resolve=True).items():
        size = int(node.pop("size", 320))
        net = hydra.utils.instantiate(node, in_ch=3).eval()
        kind = "grconv" if type(net).__name__ == "GRConvNet" else "aga"
        names = list(GRCONV_OUTPUTS if kind == "grconv" else AGA_OUTPUTS)
        path = out / "speed" / f"{name}.onnx"
        path.parent.mkdir(parents=True, exist_ok=True)
        with torch.no_grad():
            torch.onnx.export(_Deploy(net), (torch.zeros(1, 3, size, size),), str(path), opset_version=17,
                              dynamo=False, input_names=["image"], output_names=names)  # fmt: skip
        so = ort.SessionOptions()
        so.intra_op_num_threads, so.inter_op_num_threads, so.log_severity_level = threads, 1, 3
        sess = ort.InferenceSession(str(path), so, providers=["CPUExecutionProvider"])
        x = np.random.default_rng(0).standard_normal((1, 3, size, size)).astype(np.float32) * 0.2

        def once(sess=sess, x=x, names=names, kind=kind) -> None:
            outs = sess.run(None, {"image": x})
            decode({n: o[0] for n, o in zip(names, outs)}, kind, 1)

        once()
        ts = []
        c0 = time.process_time()
        for _ in range(repeats):
            t0 = time.perf_counter()
            once()
            ts.append((time.perf_counter() - t0) * 1000)
        cpu_ms = (time.process_time() - c0) * 1000 / repeats  # all threads of this process
        ms = float(np.median(ts))
        res[name] = {"ms": ms, "fps": 1000 / ms, "cpu_ms": cpu_ms, "parameters": int(sum(p.numel() for p in net.parameters())),
                     "threads": threads, "size": size, "uptime": uptime()}  # fmt: skip
        print(f"speed {name}: {ms:.1f} ms ({1000 / ms:.1f} fps), {res[name]['parameters'] / 1e6:.2f} M params")
    return res
