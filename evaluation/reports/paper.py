"""``python -m evaluation report=paper`` -- the paper reproduced in one command: ``<report.out>/paper.md``.

Runs each section's own report into ``<out>/<section>/`` (``report.order``; each also runs alone under its
``report=`` name): Table 1 (``segmentation``, the shipped YOLO-EASB per class), Table 2 (``seg_ablation``, the
4-variant study at the recipe's budget, and whether each run's validation curve had flattened), Table 3 (``grasp``:
rectangle metric, physical trials, fps, the IAFFGA / AFFGA / GR-ConvNet study), the SR table, Table 4
(``framework``), the planner and Fig. 12 (``planner``), Table 5 (``picking``); then the claims section
(``evaluation.reports.claims``): every number of the paper beside ours with a computed verdict.

A section whose inputs are missing is not run: it says what is missing and the command that makes it, and its
claims read "not measured". A section that fails says so with the error, and the others still run. The long
sections resume inside the same ``out`` folder (studies per run, Table 4 per scene, Table 5 per episode).
"""

from __future__ import annotations

import json
import re
import subprocess
import traceback
from pathlib import Path

from omegaconf import DictConfig, OmegaConf, open_dict

from evaluation.reports import claims as claims_mod
from evaluation.reports.grasp import uptime, write_atomic
from evaluation.reports.paper_measures import measured_values

TITLES = {
    "segmentation": "Table 1: YOLO-EASB instance segmentation per drug",
    "seg_ablation": "Table 2: segmentation ablation",
    "grasp": "Table 3: grasp detection",
    "super_resolution": "Super-resolution (improved SRCNN)",
    "framework": "Table 4: the multi-stage framework",
    "planner": "Trajectory planning: PSO vs IPSO, Fig. 12",
    "picking": "Table 5: simulated picking",
}
MODULES = {k: k for k in TITLES}
RESULT_FILES = {  # what each section leaves behind (reuse + measured values)
    "segmentation": "metrics.json", "seg_ablation": "seg_ablation.json", "grasp": "grasp.json",
    "super_resolution": "metrics.json", "framework": "framework.json", "planner": "results.json",
    "picking": "picking.json",
}  # fmt: skip
MD_FILES = {"segmentation": "segmentation.md", "seg_ablation": "seg_ablation.md", "grasp": "grasp.md",
            "super_resolution": "report.md", "framework": "framework.md", "planner": "report.md",
            "picking": "picking.md"}  # fmt: skip


def model_path(rc, name: str) -> Path:
    return Path(str(rc.models_dir)) / name


def requirements(name: str, rc, out: Path) -> tuple[list[str], dict]:
    """(what is missing, each with the command that makes it; report-node updates) for section ``name``."""
    fmt = {"data_root": rc.data_root, "models_dir": rc.models_dir}
    cmd = {k: str(v).format(**fmt) for k, v in rc.commands.items()}
    missing: list[str] = []
    updates: dict = {}
    data_ok = (Path(str(rc.data_root)) / "splits" / "test.txt").is_file()
    if name in ("segmentation", "seg_ablation", "grasp", "super_resolution", "framework") and not data_ok:
        missing.append(f"the synthetic set `{rc.data_root}` (splits/test.txt): `{cmd['data']}`")

    def need(file: str, what: str) -> Path:
        p = model_path(rc, file)
        if not p.is_file() or not p.with_suffix(".json").is_file():
            missing.append(f"`{p}` + `{p.with_suffix('.json').name}` ({what}): `{cmd[what]}`")
        return p

    if name == "segmentation":
        updates["checkpoint"] = str(need("yolo_easb.onnx", "segmenter"))
    elif name == "grasp":
        updates["checkpoint"] = str(need("iaffga.onnx", "grasp"))
        if not rc.train_studies and rc.sections.grasp.study.enabled:
            st = rc.sections.grasp.study
            runs = [f"{m}_s{s}" for m in st.models for s in st.seeds]
            todo = [r for r in runs if not (out / "grasp" / "runs" / r / "eval.json").is_file()]
            if todo:  # score the shipped model now; the study rows wait for their runs
                updates["study_disabled"] = (
                    f"Table 3 study rows: runs {todo} are not finished under `{out / 'grasp' / 'runs'}`; train them "
                    f"with `python -m evaluation report=paper report.out={out} report.order=[grasp]` (resumable)"
                )
                updates["partial"] = {"grasp.study": "report.train_studies=false: " + updates["study_disabled"]}
    elif name == "super_resolution":
        updates["report.improved"] = str(need("srcnn.onnx", "sr"))
        orig = model_path(rc, "srcnn_original.onnx")
        updates["report.original"] = str(orig) if orig.is_file() else None
        if not orig.is_file():  # the improved SRCNN is still scored against bicubic
            why = (f"no original SRCNN `{orig}` to compare with: `python -m training model=srcnn_original "
                   f"experiment=sr_cpu`, then `python -m training.export checkpoint=<run>/checkpoints/best-*.ckpt "
                   f"out={rc.models_dir} name=srcnn_original`")  # fmt: skip
            updates["partial"] = {"sr.improved_minus_original_db": why, "sr.cpu_speedup": why}
        seg = model_path(rc, "yolo_easb.onnx")
        updates["report.segmenter"] = str(seg) if seg.is_file() else None
    elif name == "framework":
        from evaluation.reports.framework import missing_models

        for m in missing_models(rc.sections.framework):
            role, path = m.split(": ", 1)  # a command named after the card (e.g. iaffga_scene), else the role's
            missing.append(f"`{path}` ({role}): `{cmd.get(Path(path).stem, cmd[role])}`")
    elif name == "picking":
        from evaluation.reports.picking import missing_models

        given = (rc.sections.picking.get("runs") or {}).get("learned")
        lacking = [] if given else missing_models(rc.sections.picking.models_dir)
        if "learned" in rc.sections.picking.perceptions and lacking:
            keep = [p for p in rc.sections.picking.perceptions if p != "learned"]
            updates["report.perceptions"] = keep
            updates["note"] = "perception=learned not run: model card(s) not found: " + ", ".join(
                f"`{m.split(': ', 1)[1]}`" for m in lacking
            ) + "; export them (`make weights`, or the commands of the Table 4 section)"
            if not keep:
                missing.append(updates["note"])
    elif name == "seg_ablation" and not rc.train_studies:
        sa = rc.sections.seg_ablation
        from evaluation.reports.seg_ablation import slug

        runs = [f"{slug(v)}_s{s}" for v in sa.variants for s in sa.seeds]
        todo = [r for r in runs if not (out / "seg_ablation" / "runs" / r / "eval.json").is_file()]
        if todo and not sa.get("runs_from"):
            missing.append(
                f"finished ablation runs {todo} under `{out / 'seg_ablation' / 'runs'}`: "
                f"`python -m evaluation report=paper report.out={out} report.order=[seg_ablation]` (resumable: a "
                "killed run resumes from its last.ckpt; several processes may share the folder, one seed each "
                "with report.sections.seg_ablation.seeds=[k])"
            )
    return missing, updates


def section_cfg(cfg: DictConfig, name: str, out: Path, updates: dict) -> DictConfig:
    """The config ``evaluation.reports.<name>.run`` expects: report = the section's node, report_dir = its folder."""
    node = OmegaConf.create(OmegaConf.to_container(cfg.report.sections[name], resolve=True))
    base = {k: cfg[k] for k in cfg if k not in ("report", "report_dir", "hydra")}
    sub = OmegaConf.create(OmegaConf.to_container(OmegaConf.create(base), resolve=False))
    with open_dict(sub):
        sub.report = node
        sub.report_dir = str(out / name)
        sub.checkpoint = updates.get("checkpoint")
        for key, value in updates.items():
            if key.startswith("report."):
                OmegaConf.update(sub, key, value, force_add=True)
        if "study_disabled" in updates:
            sub.report.study.enabled = False
    return sub


def demote(md: str, folder: str) -> str:
    """A section's Markdown inside paper.md: headings one level down, relative links into its folder."""
    md = re.sub(r"^(#+) ", lambda m: "#" + m.group(1) + " ", md, flags=re.M)
    return re.sub(r"\]\((?!https?:|/|#)([^)]+)\)", lambda m: f"]({folder}/{m.group(1)})", md)


def git_state() -> str:
    try:
        head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, timeout=10)
        dirty = subprocess.run(["git", "status", "--porcelain"], capture_output=True, text=True, timeout=10)
        return head.stdout.strip() + (" (uncommitted changes)" if dirty.stdout.strip() else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def run_section(cfg: DictConfig, name: str, out: Path) -> dict:
    """Run (or reuse) one section; returns {status, md, note, error}."""
    import importlib

    rc = cfg.report
    res_file = out / name / RESULT_FILES[name]
    if name in rc.reuse:
        if res_file.is_file():
            partial = requirements(name, rc, out)[1].get("partial", {})
            return {"status": "reused", "md": (out / name / MD_FILES[name]).read_text(), "partial": partial}
        return {"status": "missing", "missing": [f"`{res_file}` to reuse (report.reuse names `{name}`)"]}
    missing, updates = requirements(name, rc, out)
    if missing:
        return {"status": "missing", "missing": missing}
    print(f"== {name}: {TITLES[name]} -> {out / name}")
    try:
        module = importlib.import_module(f"evaluation.reports.{MODULES[name]}")
        md_path = module.run(section_cfg(cfg, name, out, updates))
    except Exception as err:  # a failing section is reported; the others still run
        return {"status": "failed", "error": f"{type(err).__name__}: {err}", "trace": traceback.format_exc(limit=4)}
    notes = [updates[k] for k in ("note", "study_disabled") if k in updates]
    md = Path(md_path).read_text()
    unlinked = [f.name for f in sorted((out / name).glob("*.png")) if f"({f.name})" not in md]
    if unlinked:  # every figure of the section is on the page
        md += "\n" + "\n".join(f"![{f}]({f})" for f in unlinked) + "\n"
    # measures the section could not make although it ran (an optional input missing): measure (prefix) -> why
    return {"status": "ok", "md": md, "notes": notes, "partial": updates.get("partial", {})}


def render(rc, out: Path, sections: dict, rows: list[dict]) -> str:
    smoke = bool(rc.smoke)
    lines = ["# PharmaGrasp: the paper's tables reproduced", ""]
    if smoke:
        lines += ["> **SMOKE RUN (report=quick)**: tiny synthetic set, untrained / 1-step models, tiny budgets. It "
                  "checks that the report code runs end to end; **no number here measures anything**.", ""]  # fmt: skip
    lines += [
        f"Commit {git_state()}; models `{rc.models_dir}`; data `{rc.data_root}`; folder `{out}`; `{uptime()}`.",
        "",
        "| section | status |",
        "|---|---|",
    ]
    for name, s in sections.items():
        lines.append(f"| [{TITLES[name]}](#{name}) | {s['status']} |")
    lines += ["", "[Claims: the paper's numbers beside ours](#claims)", ""]
    for name, s in sections.items():
        lines += [f'<a id="{name}"></a>', "", f"## {TITLES[name]}", ""]
        if s["status"] == "missing":
            lines += ["**Not run: its inputs are missing.**", ""] + [f"- missing: {m}" for m in s["missing"]] + [""]
            continue
        if s["status"] == "failed":
            lines += [f"**Failed**: `{s['error']}`", "", "```", s["trace"].strip(), "```", ""]
            continue
        lines += [f"- {n}" for n in s.get("notes", [])] + ([""] if s.get("notes") else [])
        lines += [demote(s["md"], name), ""]
    lines += ['<a id="claims"></a>', "", claims_mod.render(rows, smoke=smoke)]
    return "\n".join(lines) + "\n"


def run(cfg: DictConfig) -> Path:
    rc = cfg.report
    out = Path(str(rc.out))
    out.mkdir(parents=True, exist_ok=True)
    unknown = [n for n in rc.order if n not in TITLES]
    if unknown:
        from datasets.errors import ConfigError

        raise ConfigError(f"report.order: unknown section(s) {unknown}; known: {list(TITLES)}")
    claims = claims_mod.load_claims(rc.claims_file)  # a bad claims file fails before hours of work
    from evaluation.reports.framework import resolve_models_dir

    with open_dict(cfg):
        rc.models_dir = resolve_models_dir(rc.models_dir)  # every section reads the same folder
    sections = {str(n): run_section(cfg, str(n), out) for n in rc.order}
    missing = {n: ("section not run: " + "; ".join(s["missing"])) if s["status"] == "missing" else
               f"section failed: {s['error']}" for n, s in sections.items() if s["status"] in ("missing", "failed")}  # fmt: skip
    for n in TITLES:
        if n not in sections:
            missing[n] = f"section `{n}` not in report.order"
    for s in sections.values():
        missing.update({k: f"not made: {why}" for k, why in s.get("partial", {}).items()})
    for alias, n in (("seg", "segmentation"), ("ablation", "seg_ablation"), ("sr", "super_resolution")):
        if n in missing:
            missing[alias] = missing[n]  # the measure keys of these sections are shorter than their names
    measured = measured_values(out, [n for n, s in sections.items() if s["status"] in ("ok", "reused")])
    rows = claims_mod.judge_all(claims, measured, missing)
    write_atomic(out / "claims.json", json.dumps({"measured": measured, "claims": rows}, indent=2, default=str))
    md = render(rc, out, sections, rows)
    write_atomic(out / "paper.md", md)
    print(claims_mod.render(rows, smoke=bool(rc.smoke)))
    for n, s in sections.items():
        print(f"{n}: {s['status']}" + (f" ({s.get('error') or '; '.join(s.get('missing', []))})"
                                       if s["status"] in ("missing", "failed") else ""))  # fmt: skip
    return out / "paper.md"
