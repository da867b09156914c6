"""``make weights`` (``scripts/make_weights.py``): the shipped default models in ``weights/``, rebuilt from nothing.

1. a fresh synthetic set with a recorded seed and size (``python -m sim_datagen -m ... hydra/launcher=joblib``);
2. the CPU defaults trained on it with their recipes, one after the other (each recipe uses the whole machine):
   improved SRCNN ``experiment=sr_default``, YOLO-EASB ``experiment=seg_recipe90``, IAFFGA-Net ``experiment=grasp_cpu``
   on target crops (the pipeline's) and on the letterboxed scene (``data.form=scene``: Table 4's "IAFFGA alone"),
   and the paper's original SRCNN (the baseline of the SR claims, same data and steps as the improved one);
3. each best checkpoint exported (``python -m training.export``): the card records the recipe command, the data
   version, the git commit and the test metrics (``training.provenance``); this step adds the data set's seed, size
   and generation command;
4. fp16 (onnxruntime's float16 converter, float32 inputs and outputs kept) when the models exceed ``--max-mb``;
5. the ``.onnx`` + ``.json`` pairs copied into ``weights/`` (temp file + rename each).

Resumable: a complete data set is not regenerated (``sim_datagen`` also resumes a partial one), a finished run
(its ``metrics.csv`` holds test metrics) is not retrained, an unfinished one resumes from its ``last.ckpt``.
``--dry-run`` prints the commands and runs nothing.
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

RECIPES = {  # weights/<name>.onnx <- python -m training <overrides> data.root=<the fresh set>
    "srcnn": ["model=srcnn", "experiment=sr_default"],
    "yolo_easb": ["model=yolo_easb", "experiment=seg_recipe90"],  # the shipped model's recipe (its card)
    "iaffga": ["model=iaffga", "experiment=grasp_cpu"],
    "iaffga_scene": ["model=iaffga", "experiment=grasp_cpu", "data.form=scene"],  # Table 4's "IAFFGA alone" row
    # the paper's original SRCNN (9-1-5), the baseline its improved SRCNN is claimed to beat: the same data and the
    # same 5000 steps as srcnn (no wall-clock cap: it is slower per step), for report=paper's claims
    "srcnn_original": ["model=srcnn_original", "experiment=sr_default", "trainer.max_time=null"],
}
MAX_MB = 40.0


@dataclass
class Plan:
    data: Path = Path("data/synth/w12")
    n_scenes: int = 3000
    seed: int = 12
    workers: int = 2
    runs: Path = Path("outputs/weights")
    out: Path = Path("weights")
    fp16: str = "auto"  # auto (only above max_mb) | always | never
    max_mb: float = MAX_MB
    python: str = sys.executable
    models: tuple[str, ...] = tuple(RECIPES)
    checkpoints: dict | None = None  # name -> an already trained checkpoint: no data / training step for it


def datagen_command(plan: Plan) -> list[str]:
    return [
        plan.python, "-m", "sim_datagen", "-m", f"out={plan.data}", f"n_scenes={plan.n_scenes}", f"seed={plan.seed}",
        f"shard_id=range(0,{plan.workers})", f"num_shards={plan.workers}", "hydra/launcher=joblib",
    ]  # fmt: skip


def run_dir(plan: Plan, name: str) -> Path:
    return plan.runs / name


def train_command(plan: Plan, name: str) -> list[str]:
    """The recipe on the fresh set into ``<runs>/<name>``; resumes from its ``last.ckpt`` when there is one."""
    run = run_dir(plan, name)
    cmd = [plan.python, "-m", "training", *RECIPES[name], f"data.root={plan.data}", f"hydra.run.dir={run}"]
    last = run / "checkpoints" / "last.ckpt"
    if last.is_file():
        cmd.append(f"ckpt_path={last}")
    return cmd


def best_checkpoint(run: Path) -> Path | None:
    """The newest ``best-*.ckpt`` of a run (``last.ckpt`` when the run kept no best)."""
    ckpts = sorted((run / "checkpoints").glob("best-*.ckpt"), key=lambda p: p.stat().st_mtime)
    if ckpts:
        return ckpts[-1]
    last = run / "checkpoints" / "last.ckpt"
    return last if last.is_file() else None


def run_finished(run: Path) -> bool:
    from training.provenance import read_test_metrics

    return bool(read_test_metrics(run))


def export_command(plan: Plan, name: str, checkpoint: Path | str) -> list[str]:
    return [plan.python, "-m", "training.export", f"checkpoint={checkpoint}", f"out={plan.runs / 'export'}",
            f"name={name}"]  # fmt: skip


def data_record(plan: Plan) -> dict:
    from datasets.splits import split_files_digest

    return {
        "root": str(plan.data),
        "n_scenes": int(plan.n_scenes),
        "seed": int(plan.seed),
        "command": "python " + shlex.join(datagen_command(plan)[1:]),
        "split_files_digest": split_files_digest(plan.data),
    }


def finalise_card(card_path: Path, data: dict, precision: str, built_by: str, **extra) -> dict:
    """Add the data set record, the precision and the build command to an exported card (temp + rename)."""
    card = json.loads(card_path.read_text())
    card.update(data=data, precision=precision, built_by=built_by, **extra)
    tmp = card_path.with_name(f".{card_path.name}.tmp")
    tmp.write_text(json.dumps(card, indent=2))
    os.replace(tmp, card_path)
    return card


def to_fp16(onnx_path: Path) -> float:
    """Convert the weights to float16 in place (float32 inputs/outputs kept); return the max |fp16 - fp32| of the
    first output on a seeded random input (the cost on the network's own numbers; the reports give the metric)."""
    import numpy as np
    import onnx
    import onnxruntime as ort
    from onnxruntime.transformers.float16 import convert_float_to_float16

    def run(path: Path):
        sess = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
        inp = sess.get_inputs()[0]
        shape = [d if isinstance(d, int) else {0: 1}.get(i, 32) for i, d in enumerate(inp.shape)]
        x = np.random.default_rng(0).random(shape, dtype=np.float32)
        return sess.run(None, {inp.name: x})[0]

    ref = run(onnx_path)
    model = convert_float_to_float16(onnx.load(str(onnx_path)), keep_io_types=True)
    tmp = onnx_path.with_name(f".{onnx_path.name}.fp16.tmp")
    onnx.save(model, str(tmp))
    os.replace(tmp, onnx_path)
    return float(np.abs(run(onnx_path).astype(np.float64) - ref).max())


def install(staging: Path, out: Path, names) -> list[Path]:
    """Copy ``<staging>/<name>.{onnx,json}`` into ``out`` (temp file + rename each; the card last)."""
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for name in names:
        for suffix in (".onnx", ".json"):
            src, dst = staging / f"{name}{suffix}", out / f"{name}{suffix}"
            tmp = out / f".{name}{suffix}.tmp"
            shutil.copyfile(src, tmp)
            os.replace(tmp, dst)
            written.append(dst)
    return written


def build(plan: Plan, dry_run: bool = False, run=subprocess.run) -> list[list[str]]:
    """Run (or, with ``dry_run``, print) every step; return the commands in order."""
    from sim_datagen.default_set import is_complete

    done: list[list[str]] = []

    def step(cmd: list[str], why: str) -> None:
        print(f"[make weights] {why}: {shlex.join(cmd)}", flush=True)
        done.append(cmd)
        if not dry_run:
            run(cmd, check=True)

    given = {k: Path(str(v)) for k, v in (plan.checkpoints or {}).items()}
    to_train = [n for n in plan.models if n not in given]
    if not to_train:
        print(f"[make weights] data: the given checkpoints were trained on {plan.data} (recorded in the cards)")
    elif is_complete(plan.data, plan.n_scenes):
        print(f"[make weights] data: {plan.data} is complete ({plan.n_scenes} scenes, seed {plan.seed})")
    else:
        step(datagen_command(plan), f"data: {plan.n_scenes} fresh scenes, seed {plan.seed}")
    for name in to_train:
        if run_finished(run_dir(plan, name)):
            print(f"[make weights] train {name}: {run_dir(plan, name)} is finished (test metrics logged)")
        else:
            step(train_command(plan, name), f"train {name}")
    staging = plan.runs / "export"
    for name in plan.models:
        ckpt = given.get(name) or (best_checkpoint(run_dir(plan, name)) if not dry_run else None)
        step(export_command(plan, name, ckpt or run_dir(plan, name) / "checkpoints" / "best-*.ckpt"), f"export {name}")
    if dry_run:
        print(f"[make weights] then: fp16={plan.fp16} (auto: above {plan.max_mb} MB in all), cards finalised, "
              f"copied into {plan.out}/")  # fmt: skip
        return done
    total_mb = sum((staging / f"{n}.onnx").stat().st_size for n in plan.models) / 2**20
    half = plan.fp16 == "always" or (plan.fp16 == "auto" and total_mb > plan.max_mb)
    data = data_record(plan)
    built_by = "make weights: python scripts/make_weights.py " + shlex.join(sys.argv[1:])
    for name in plan.models:  # the card's own data version (root@digest) must be the set recorded beside it
        version = str(json.loads((staging / f"{name}.json").read_text()).get("data_version", ""))
        root = Path(plan.data).resolve()
        same = (data["split_files_digest"], str(root), f"{root.parent.name}/{root.name} (")  # digest, seg/grasp, SR
        if not any(key in version for key in same):
            from datasets.errors import ConfigError

            raise ConfigError(
                f"--data {plan.data}: {name} was trained on {version or 'an unknown set'}, not on this set (split-file "
                f"digest {data['split_files_digest']}); pass the --data/--seed/--n-scenes of the set it was trained on"
            )
    for name in plan.models:
        extra = {"fp16_max_abs_diff": to_fp16(staging / f"{name}.onnx")} if half else {}
        finalise_card(staging / f"{name}.json", data, "fp16" if half else "fp32", built_by, **extra)
    from inference.model_card import check_model

    for name in plan.models:
        check_model(staging / f"{name}.onnx", shipped=True)
    written = install(staging, plan.out, plan.models)
    size = sum(p.stat().st_size for p in written) / 2**20
    print(f"[make weights] {plan.out}/: {', '.join(p.name for p in written)} ({size:.1f} MB, "
          f"{'fp16' if half else 'fp32'}; fp32 models were {total_mb:.1f} MB)")  # fmt: skip
    return done


def parse(argv: list[str]) -> tuple[Plan, bool]:
    ap = argparse.ArgumentParser(prog="make weights", description=__doc__.split("\n\n")[0])
    d = Plan()
    ap.add_argument("--data", type=Path, default=None, help="fresh data set root (default data/synth/w<seed>)")
    ap.add_argument("--n-scenes", type=int, default=d.n_scenes)
    ap.add_argument("--seed", type=int, default=d.seed)
    ap.add_argument("--workers", type=int, default=d.workers, help="datagen processes")
    ap.add_argument("--runs", type=Path, default=d.runs, help="training run folders + export staging")
    ap.add_argument("--out", type=Path, default=d.out)
    ap.add_argument("--fp16", choices=("auto", "always", "never"), default=d.fp16)
    ap.add_argument("--max-mb", type=float, default=d.max_mb)
    ap.add_argument("--models", default=",".join(RECIPES), help=f"subset of {','.join(RECIPES)}")
    ap.add_argument("--checkpoint", action="append", default=[], metavar="NAME=PATH",
                    help="use this trained checkpoint for NAME (no data / training step for it); --data, --seed and "
                    "--n-scenes then describe the set it was trained on, e.g. --data data/synth/v2 --seed 0")
    ap.add_argument("--dry-run", action="store_true", help="print the commands, run nothing")
    a = ap.parse_args(argv)
    models = tuple(m for m in a.models.split(",") if m)
    bad = [m for m in models if m not in RECIPES]
    if bad:
        ap.error(f"--models: unknown {bad}; choose from {list(RECIPES)}")
    checkpoints = {}
    for item in a.checkpoint:
        name, _, path = item.partition("=")
        if name not in models or not path:
            ap.error(f"--checkpoint {item!r}: use NAME=PATH with NAME in {list(models)}")
        if not Path(path).is_file():
            ap.error(f"--checkpoint {item!r}: {path} is not a file")
        checkpoints[name] = Path(path)
    plan = Plan(
        data=a.data or Path(f"data/synth/w{a.seed}"), n_scenes=a.n_scenes, seed=a.seed, workers=a.workers,
        runs=a.runs, out=a.out, fp16=a.fp16, max_mb=a.max_mb, models=models, checkpoints=checkpoints,
    )  # fmt: skip
    return plan, a.dry_run


def main(argv: list[str] | None = None) -> int:
    plan, dry_run = parse(sys.argv[1:] if argv is None else argv)
    try:
        build(plan, dry_run=dry_run)
    except subprocess.CalledProcessError as err:
        print(f"error: step failed ({err.returncode}): {shlex.join(err.cmd)}; re-run `make weights` to resume",
              file=sys.stderr)  # fmt: skip
        return 1
    except (ValueError, OSError) as err:  # ConfigError / DataError / ModelCardError and missing files
        print(f"error: {err}", file=sys.stderr)
        return 2
    return 0
