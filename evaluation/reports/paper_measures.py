"""The measured values of report=paper, read from what each section wrote, under the keys the claims file's
``measure`` fields name (conf/claims/paper.yaml). Percentages in points; a value a section did not produce is
absent (its claims read "not measured"). Also the flattening check of the study runs' validation curves."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np

SEG_MONITORS = ("val/mask_map50", "val/rect_acc", "val/psnr_gain")


def _load(path: Path) -> dict | None:
    try:
        return json.loads(path.read_text())
    except (OSError, json.JSONDecodeError):
        return None


def _pct(x) -> float | None:
    return None if x is None or (isinstance(x, float) and math.isnan(x)) else 100.0 * float(x)


def seg_row(prefix: str, names: list[str], per_class: list[float], p: float, r: float, map50: float) -> dict:
    out = {f"{prefix}.{c}": _pct(v) for c, v in zip(names, per_class)}
    return out | {f"{prefix}.P": _pct(p), f"{prefix}.R": _pct(r), f"{prefix}.map50": _pct(map50)}


def segmentation(d: dict) -> dict:
    row = d["rows"][0]
    return seg_row("seg", row["class_names"], row["per_class_map50"], row["precision"], row["recall"], row["map50"])


def seg_ablation(d: dict) -> dict:
    agg = d["aggregate"]
    out = {}
    for v, a in agg.items():
        out |= seg_row(f"ablation.{v}", a["class_names"], a["per_class_map50"], a["precision"]["mean"],
                       a["recall"]["mean"], a["map50"]["mean"])  # fmt: skip
    base = agg.get("YOLOv5")
    if base:
        for v, a in agg.items():
            if v != "YOLOv5":
                out[f"ablation.{v}.gain_P"] = 100 * (a["precision"]["mean"] - base["precision"]["mean"])
                out[f"ablation.{v}.gain_map50"] = 100 * (a["map50"]["mean"] - base["map50"]["mean"])
    singles = [agg[v]["map50"]["mean"] for v in ("YOLOv5+E-A-SPPFCSPC", "YOLOv5+BiFPNC") if v in agg]
    if "YOLO-EASB" in agg and singles:
        out["ablation.YOLO-EASB.margin_map50"] = 100 * (agg["YOLO-EASB"]["map50"]["mean"] - max(singles))
    return out


def grasp(d: dict) -> dict:
    out = {}
    main = d.get("main")
    if main:
        out["grasp.iaffga.acc"] = _pct(main["rect_acc"])
        out["grasp.iaffga.fps"] = main["speed"]["fps_full"]
        pos = (main.get("physical") or {}).get("positive")
        if pos:
            out["grasp.iaffga.physical"] = _pct(pos["success_rate"])
    agg = (d.get("study") or {}).get("aggregate") or {}
    for m, a in agg.items():
        out[f"grasp.study.{m}.acc"] = _pct(a["rect_acc"][0])
        out[f"grasp.study.{m}.fps"] = a["fps"][0]
        if "physical" in a:
            out[f"grasp.study.{m}.physical"] = _pct(a["physical"][0])
    if "iaffga" in agg and "affga" in agg:
        out["grasp.study.gain_iaffga_affga"] = 100 * (agg["iaffga"]["rect_acc"][0] - agg["affga"]["rect_acc"][0])
        out["grasp.study.speedup_iaffga_affga_pct"] = 100 * (agg["iaffga"]["fps"][0] / agg["affga"]["fps"][0] - 1)
    return out


def super_resolution(d: dict) -> dict:
    q, t = d["quality"], d["timing_ms"]
    out = {}
    if "Improved SRCNN" in q:
        out["sr.gain_db"] = q["Improved SRCNN"]["psnr"] - q["Bicubic"]["psnr"]
        if "Original SRCNN" in q:
            out["sr.improved_minus_original_db"] = q["Improved SRCNN"]["psnr"] - q["Original SRCNN"]["psnr"]
            out["sr.cpu_speedup"] = t["Original SRCNN"]["frame_cpu_ms"] / max(t["Improved SRCNN"]["frame_cpu_ms"], 1e-9)
    return out


def framework(d: dict) -> dict:
    out = {}
    by_pipe = {r["pipeline"]: r["summary"] for r in d["rows"].values()}
    for p, s in by_pipe.items():
        out[f"framework.{p}.acc"] = _pct(s["acc"])
        out[f"framework.{p}.acc_top1"] = _pct(s.get("acc_top1"))
        if s.get("total_ms"):
            out[f"framework.{p}.time_s"] = s["total_ms"]["median"] / 1e3

    def diff(a, b, key, scale=1.0):
        if f"framework.{a}.{key}" in out and f"framework.{b}.{key}" in out:
            return scale * (out[f"framework.{a}.{key}"] - out[f"framework.{b}.{key}"])
        return None

    out["framework.gain_seg"] = diff("no_sr", "grasp_only", "acc")
    out["framework.gain_sr_frame"] = diff("paper", "no_sr", "acc")
    out["framework.gain_sr_crop"] = diff("sr_crop", "no_sr", "acc")
    out["framework.extra_time_seg_s"] = diff("no_sr", "grasp_only", "time_s")
    out["framework.extra_time_sr_s"] = diff("paper", "no_sr", "time_s")
    return {k: v for k, v in out.items() if v is not None}


def planner(d: dict) -> dict:
    rd = d["summary"]["random"]
    out = {"planner.saved_s": rd["saved_ipso_mean"], "planner.feasible": bool(rd["all_exact_feasible"])}
    ipso, pso = rd["ipso"]["it1_median"], rd["pso"]["it1_median"]
    if np.isfinite(ipso):
        out["planner.ipso_iters"] = ipso
    if np.isfinite(pso):
        out["planner.pso_iters"] = pso
    if np.isfinite(ipso) and np.isfinite(pso) and pso > 0:
        out["planner.iter_saving_pct"] = 100 * (1 - ipso / pso)
    return out


def picking(d: dict) -> dict:
    from evaluation.reports.picking import per_ten

    out = {}
    for perception, r in d.items():
        k = f"picking.{perception}"
        tens = {c: per_ten(v[0], v[2]) for c, v in r["per_class"].items() if len(v) > 2 and v[2]}  # per 10 presented
        out |= {f"{k}.{c}": v for c, v in tens.items()}
        out[f"{k}.success_pct"] = _pct(r["success_rate"])
        out[f"{k}.declutter_pct"] = _pct(r["declutter_rate"])
        out[f"{k}.time_max_min"] = float(np.max(r["time_min"]))
        out[f"{k}.time_mean_min"] = float(np.mean(r["time_min"]))
        out |= {f"{k}.time_min.{i + 1}": t for i, t in enumerate(r["time_min"])}
        if "Niu" in tens and len(tens) > 1:
            out[f"{k}.niu_deficit"] = float(np.mean([v for c, v in tens.items() if c != "Niu"])) - tens["Niu"]
    return out


READERS = {
    "segmentation": ("metrics.json", segmentation), "seg_ablation": ("seg_ablation.json", seg_ablation),
    "grasp": ("grasp.json", grasp), "super_resolution": ("metrics.json", super_resolution),
    "framework": ("framework.json", framework), "planner": ("results.json", planner),
    "picking": ("picking.json", picking),
}  # fmt: skip


def measured_values(out: Path, sections: list[str]) -> dict:
    """{measure key: value} from the result files of the finished ``sections`` under ``out``."""
    values: dict = {}
    for name in sections:
        file, reader = READERS[name]
        d = _load(out / name / file)
        if d is not None:
            values |= {k: v for k, v in reader(d).items() if v is not None}
    return values


def validation_curve(run: Path) -> list[float]:
    """The monitored validation metric of a study run, in order: from its ``metrics.csv`` files, else from the
    ``val_curve`` its scored ``eval.json`` keeps (the part of a scored run that git tracks)."""
    vals: list[float] = []
    for f in sorted(run.glob("**/metrics.csv")):
        with open(f, newline="") as fh:
            rows = list(csv.DictReader(fh))
        col = next((c for c in SEG_MONITORS if rows and c in rows[0]), None)
        if col:
            vals += [float(r[col]) for r in rows if r.get(col) not in (None, "")]
    cache = run / "eval.json"
    if not vals and cache.is_file():
        vals = [float(v) for v in json.loads(cache.read_text()).get("val_curve", [])]
    return vals


def curve_status(run_dirs: list[Path], tol: float) -> list[dict]:
    """Per study run: its validations of the monitored metric (metrics.csv) and whether the last two differ by
    at most ``tol`` (flattened); one validation -> "unknown (one validation)"."""
    out = []
    for run in run_dirs:
        vals = validation_curve(run)
        row = {"run": run.name, "n": len(vals), "last": "-", "previous": "-", "change": "-"}
        if len(vals) >= 2:
            change = vals[-1] - vals[-2]
            row |= {"last": f"{vals[-1]:.4f}", "previous": f"{vals[-2]:.4f}", "change": f"{change:+.4f}",
                    "flat": "yes" if abs(change) <= tol else "no (still moving)"}  # fmt: skip
        else:
            row["flat"] = "unknown (one validation)" if vals else "unknown (no metrics.csv)"
            if vals:
                row["last"] = f"{vals[-1]:.4f}"
        out.append(row)
    return out


def render_curves(rows: list[dict], tol: float) -> str:
    lines = [
        "**Did each run's validation curve flatten?** (the last two validations of the monitored metric in the "
        f"run's metrics.csv; flattened when they differ by <= {tol})",
        "",
        "| run | validations | last | previous | change | flattened |",
        "|---|---:|---:|---:|---:|---|",
    ]
    lines += [f"| {f['run']} | {f['n']} | {f['last']} | {f['previous']} | {f['change']} | {f['flat']} |" for f in rows]
    return "\n".join(lines) + "\n"
