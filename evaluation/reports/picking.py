"""``python -m evaluation report=picking`` -- the paper's Table 5 in the simulated cell.

For each perception (``oracle``: the simulator's masks and grasps, the execution stack alone; ``learned``: the
ONNX models of ``models_dir``), ``report.episodes`` 10-drug episodes run through ``inference.run.run`` (the same
code as ``python -m inference``) into ``<report_dir>/<perception>/`` -- resumable, finished seeds are skipped --
or a finished run folder given by ``report.runs.<perception>`` is read. The table: successes / attempts per drug
class (and per 10 grasps, the paper's "x/10"), simulated minutes per experiment, grasp success rate and declutter
rate (pooled and mean +- s.d. over episodes).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from omegaconf import DictConfig

from datasets.errors import ConfigError, DataError
from evaluation.reports.framework import MODEL_KEYS, compose, resolve_models_dir
from evaluation.reports.grasp import write_atomic
from inference.report import read_jsonl

PAPER_ORDER = ("VE", "Yun", "Ban", "Ory", "Hyd", "Niu", "Lia", "Yin", "Amo", "Cel")  # Table 5's columns


def missing_models(models_dir: str | Path) -> list[str]:
    """The cards the learned pipeline (conf/pipeline/paper.yaml: SR + YOLO-EASB + IAFFGA) needs and lacks."""
    root = Path(resolve_models_dir(models_dir))
    return [f"{k}: {root / v}" for k, v in MODEL_KEYS.items() if not (root / v).is_file()]


def episode_overrides(rc, perception: str, out: Path) -> list[str]:
    classes = list(rc.classes) if rc.get("classes") else None
    pile = [f"classes=[{','.join(map(str, classes))}]", f"n_drugs={len(classes)}"] if classes else [f"n_drugs={int(rc.n_drugs)}"]
    return [f"perception={perception}", f"episodes={int(rc.episodes)}", f"seed={int(rc.seed)}", *pile, f"out={out}",
            f"pipeline.models.dir={resolve_models_dir(rc.models_dir)}", *[str(o) for o in rc.get("overrides") or []]]  # fmt: skip


def run_episodes(rc, perception: str, out: Path) -> Path:
    """``python -m inference`` for one perception into ``out`` (resumes a partial run)."""
    from inference.run import run as run_inference

    if perception == "learned":
        missing = missing_models(rc.models_dir)
        if missing:
            raise FileNotFoundError(
                f"perception=learned: model card(s) not found: {', '.join(missing)}; export them with "
                "`python -m training.export checkpoint=<best.ckpt> out=<report.models_dir>` or set report.models_dir"
            )
    cfg = compose("infer", episode_overrides(rc, perception, out))
    return run_inference(cfg)


def summarise(run_dir: Path) -> dict:
    """Table 5 numbers of a finished run folder (episodes.jsonl)."""
    episodes = sorted(read_jsonl(run_dir / "episodes.jsonl"), key=lambda e: e["seed"])
    if not episodes:
        raise DataError(f"{run_dir}/episodes.jsonl: no finished episode (run `python -m inference out={run_dir}`)")
    per_class: dict[str, list[int]] = {}  # class -> [successes, attempts, drugs presented]
    for e in episodes:
        for c in e["classes"]:
            per_class.setdefault(c, [0, 0, 0])[2] += 1
        for c, (s, n) in e["per_class"].items():
            acc = per_class.setdefault(c, [0, 0, 0])
            acc[0] += int(s)
            acc[1] += int(n)
    n_att = sum(e["attempts"] for e in episodes)
    n_ok = sum(e["successes"] for e in episodes)
    n_obj = sum(e["n_objects"] for e in episodes)
    n_rem = sum(e["removed"] for e in episodes)
    minutes = [e["sim_time_s"] / 60 for e in episodes]
    rates = [e["successes"] / e["attempts"] for e in episodes if e["attempts"]]
    declutter = [e["removed"] / e["n_objects"] for e in episodes if e["n_objects"]]
    sd = lambda v: float(np.std(v, ddof=1)) if len(v) > 1 else 0.0  # noqa: E731
    return {
        "run_dir": str(run_dir), "episodes": len(episodes), "seeds": [e["seed"] for e in episodes],
        "per_class": per_class, "attempts": n_att, "successes": n_ok,
        "success_rate": n_ok / n_att if n_att else float("nan"),
        "success_rate_mean_sd": [float(np.mean(rates)) if rates else float("nan"), sd(rates)],
        "declutter_rate": n_rem / n_obj if n_obj else float("nan"),
        "declutter_mean_sd": [float(np.mean(declutter)) if declutter else float("nan"), sd(declutter)],
        "time_min": minutes, "ends": {k: sum(e["end"] == k for e in episodes) for k in {e["end"] for e in episodes}},
        "wrong_in_box": sum(e["wrong_in_box"] for e in episodes),
    }  # fmt: skip


def per_ten(s: int, n: int) -> float:
    """Successes per 10 drugs of a class presented (the paper's x/10: each drug once in each of 10 experiments)."""
    return 10.0 * s / n if n else float("nan")


def render(results: dict[str, dict], rc) -> str:
    lines = [
        "# Simulated picking (paper Table 5)",
        "",
        f"`python -m inference` in the simulated UR5 cell: {rc.episodes} episodes (pile seeds {rc.seed}.."
        f"{int(rc.seed) + int(rc.episodes) - 1}) of "
        + (f"one drug of each class {list(rc.classes)}" if rc.get("classes") else f"{rc.n_drugs} drugs of random classes")
        + ", 250 mm/s TCP cap. The paper places each of its 10 drugs once in each of 10 experiments and counts "
        "the experiments where it was picked (x/10): *picked / presented* is that count; a drug may take several "
        "attempts (*successes / attempts*, the grasp success rate).",
        "",
    ]
    for perception, r in results.items():
        classes = [c for c in PAPER_ORDER if c in r["per_class"]] + sorted(set(r["per_class"]) - set(PAPER_ORDER))
        pc = r["per_class"]
        lines += [f"## perception={perception} (`{r['run_dir']}`)", ""]
        lines += [
            "| drug | " + " | ".join(classes) + " |",
            "|---" * (len(classes) + 1) + "|",
            "| picked / presented | " + " | ".join(f"{pc[c][0]}/{pc[c][2]}" for c in classes) + " |",
            "| per 10 presented | " + " | ".join(f"{per_ten(pc[c][0], pc[c][2]):.1f}" for c in classes) + " |",
            "| successes / attempts | " + " | ".join(f"{pc[c][0]}/{pc[c][1]}" for c in classes) + " |",
            "",
        ] if classes else ["No drug was presented."]
        lines += [
            "| experiment | " + " | ".join(str(i + 1) for i in range(len(r["time_min"]))) + " |",
            "|---" * (len(r["time_min"]) + 1) + "|",
            "| time / min (sim) | " + " | ".join(f"{t:.2f}" for t in r["time_min"]) + " |",
            "",
            f"- grasp success (successes / attempts): {r['successes']}/{r['attempts']} = {100 * r['success_rate']:.1f} % pooled; "
            f"{100 * r['success_rate_mean_sd'][0]:.1f} ± {100 * r['success_rate_mean_sd'][1]:.1f} % over episodes",
            f"- declutter rate: {100 * r['declutter_rate']:.1f} % pooled; {100 * r['declutter_mean_sd'][0]:.1f} ± "
            f"{100 * r['declutter_mean_sd'][1]:.1f} % over episodes",
            f"- time per experiment: mean {np.mean(r['time_min']):.2f}, max {np.max(r['time_min']):.2f} min (sim)",
            f"- episode ends: {r['ends']}; wrong drugs in the box: {r['wrong_in_box']}",
            "",
        ]
    return "\n".join(lines)


def figure(results: dict[str, dict], path: Path) -> Path:
    """Picked / presented per drug (the paper's x/10 scale) for each perception."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    classes = [c for c in PAPER_ORDER if any(c in r["per_class"] for r in results.values())]
    fig, ax = plt.subplots(figsize=(9, 3.2))
    width = 0.8 / max(len(results), 1)
    for k, (perception, r) in enumerate(results.items()):
        pc = r["per_class"]
        vals = [per_ten(pc[c][0], pc[c][2]) if c in pc else np.nan for c in classes]
        ax.bar(np.arange(len(classes)) + k * width, vals, width, label=f"perception={perception}")
    ax.set_xticks(np.arange(len(classes)) + width * (len(results) - 1) / 2, classes)
    ax.set_ylim(0, 10.5)
    ax.set_ylabel("picked per 10 presented")
    ax.set_title("Table 5: simulated picking per drug")
    ax.legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def run(cfg: DictConfig) -> Path:
    rc = cfg.report
    out = Path(str(cfg.report_dir))
    out.mkdir(parents=True, exist_ok=True)
    if not rc.perceptions:
        raise ConfigError("report.perceptions is empty: give oracle and/or learned")
    results = {}
    for perception in rc.perceptions:
        perception = str(perception)
        if perception not in ("oracle", "learned"):
            raise ConfigError(f"report.perceptions: {perception!r} is not one of oracle, learned")
        given = (rc.get("runs") or {}).get(perception)
        run_dir = Path(str(given)) if given else out / perception
        if not given:
            run_episodes(rc, perception, run_dir)
        results[perception] = summarise(run_dir)
    write_atomic(out / "picking.json", json.dumps(results, indent=2))
    md = render(results, rc) + f"\n![Table 5]({figure(results, out / 'picking.png').name})\n"
    write_atomic(out / "picking.md", md)
    print(md)
    return out / "picking.md"
