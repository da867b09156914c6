"""The default synthetic set, generated on first use: ``python -m training model=yolo_easb`` on a fresh clone.

A data config (``conf/data/synth_seg.yaml``, ``sr_pairs.yaml``, ``synth_grasp.yaml``) and a report config
(``conf/report/*.yaml``) carry a marker beside their root::

    root: ${paths.synth_default.root}          # report configs: data_root
    auto_generate: ${paths.synth_default}      # {root, n_scenes, seed}: conf/paths/default.yaml

The rule (``ensure_data_root``): the root is generated when it is missing (or a killed generation left it
incomplete) AND it is the marker's own root, i.e. the resolved ``data.root`` equals the resolved
``auto_generate.root``. The comparison is on paths, not on where the value came from, so it holds whichever way
the root was set: the config default, an experiment (``experiment=seg_cpu`` names the same set), a sweep, or
the command line naming the default path itself. Any other root, e.g. a user's ``data.root=/my/photos``, that is
missing stays an error naming the key. ``data.auto_generate=null`` turns generation off.

Generation goes through ``sim_datagen.run.run`` on ``conf/datagen.yaml`` with ``out``, ``n_scenes`` and ``seed``
(the same scenes ``python -m sim_datagen out=<root> n_scenes=<N> seed=<S>`` writes), sharded over spawned worker
processes (``sim_datagen``'s own ``shard_id``/``num_shards``, so the scenes do not depend on the worker count).
Crash safety is ``sim_datagen``'s: a scene folder appears only by renaming a complete temp folder, and the split
files are written at the end of a run. A set is complete when its split files list every scene ``0..N-1`` (less
those every re-draw rejected, recorded in ``auto_generate.json``), so a killed generation is resumed on the next
use instead of being taken for a finished set.
"""

from __future__ import annotations

import json
import logging
import os
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path

from datasets.errors import ConfigError, DataError
from datasets.splits import SPLIT_NAMES

log = logging.getLogger("sim_datagen")

CONF_DIR = Path(__file__).resolve().parents[1] / "conf"
MARKER = (
    "auto_generate.json"  # in the set's root: how it was generated, and the scenes every re-draw rejected
)
MAX_WORKERS = 4


def generation_command(root, n_scenes: int, seed: int) -> str:
    return f"python -m sim_datagen out={root} n_scenes={int(n_scenes)} seed={int(seed)}"


def _listed_ids(root: Path) -> set[str] | None:
    ids: set[str] = set()
    for split in SPLIT_NAMES:
        f = root / "splits" / f"{split}.txt"
        if not f.is_file():
            return None
        ids |= {line.strip() for line in f.read_text().splitlines() if line.strip()}
    return ids


def rejected_scenes(root: Path) -> set[int]:
    """Scene indices a finished auto-generation could not draw (recorded in ``auto_generate.json``)."""
    try:
        return {int(i) for i in json.loads((root / MARKER).read_text()).get("failed", [])}
    except (OSError, ValueError, AttributeError, TypeError):
        return set()


def is_complete(root, n_scenes: int) -> bool:
    """True when ``root``'s split files list every scene ``0..n_scenes-1`` (less the recorded rejected ones)."""
    root = Path(root)
    listed = _listed_ids(root) if root.is_dir() else None
    if listed is None:
        return False
    skip = rejected_scenes(root)
    return all(f"scene_{i:06d}" in listed for i in range(int(n_scenes)) if i not in skip)


def datagen_config(out, n_scenes: int, seed: int, progress: bool = True) -> dict:
    """``conf/datagen.yaml`` composed with out / n_scenes / seed (Hydra's compose API), as a plain dict."""
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra
    from omegaconf import OmegaConf

    overrides = [
        f"out={out}",
        f"n_scenes={int(n_scenes)}",
        f"seed={int(seed)}",
        f"progress={str(bool(progress)).lower()}",
    ]
    if GlobalHydra.instance().is_initialized():  # inside `python -m training` / `python -m evaluation`
        cfg = compose(config_name="datagen", overrides=overrides)
    else:
        with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
            cfg = compose(config_name="datagen", overrides=overrides)
    return OmegaConf.to_container(cfg, resolve=True)


def _run_shard(conf: dict, shard_id: int, num_shards: int) -> dict:
    """One shard in a spawned worker (its own MuJoCo/EGL context, released when the worker exits)."""
    logging.basicConfig(level=logging.WARNING)
    from omegaconf import OmegaConf

    from sim_datagen import gl  # noqa: F401  (MUJOCO_GL=egl before mujoco loads)
    from sim_datagen.run import run

    return run(OmegaConf.create({**conf, "shard_id": shard_id, "num_shards": num_shards}))


def default_workers() -> int:
    return max(1, min(MAX_WORKERS, os.cpu_count() or 1))


def generate(root, n_scenes: int, seed: int, workers: int | None = None, progress: bool = True) -> dict:
    """Generate (or complete) the set at ``root``; return ``{"generated", "failed", "splits"}``."""
    root = Path(root)
    workers = max(1, min(int(workers or default_workers()), max(1, int(n_scenes))))
    conf = datagen_config(root, n_scenes, seed, progress)
    ctx = get_context("spawn")
    with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
        jobs = [pool.submit(_run_shard, conf, k, workers) for k in range(workers)]
        summaries = [j.result() for j in jobs]
    failed = sorted(i for s in summaries for i in s["failed"])
    # the shard that finished last rewrote the split files from every finished scene
    counts = {s: len((root / "splits" / f"{s}.txt").read_text().split()) for s in SPLIT_NAMES}
    record = {
        "n_scenes": int(n_scenes),
        "seed": int(seed),
        "failed": failed,
        "command": generation_command(root, n_scenes, seed),
    }
    tmp = root / f".{MARKER}.{os.getpid()}.tmp"
    tmp.write_text(json.dumps(record, indent=1))
    os.replace(tmp, root / MARKER)
    return {"generated": sum(s["generated"] for s in summaries), "failed": failed, "splits": counts}


def ensure_data_root(root, auto_generate, key: str = "data.root", workers: int | None = None) -> Path | None:
    """Make sure the data root of a config can be read: generate the default set when it is missing, raise
    one DataError naming ``key`` when another root is missing. ``auto_generate``: the marker (``{root,
    n_scenes, seed}``) or None (no generation: the data module reports a missing root itself)."""
    if root is None:
        return None
    root = Path(str(root)).expanduser()
    if not auto_generate:
        return root
    for k in ("root", "n_scenes", "seed"):
        if auto_generate.get(k) is None:
            raise ConfigError(
                f"{key.rsplit('.', 1)[0]}.auto_generate.{k} is missing; it needs root, n_scenes, seed"
            )
    default = Path(str(auto_generate["root"])).expanduser()
    n, seed = int(auto_generate["n_scenes"]), int(auto_generate["seed"])
    if root.resolve() != default.resolve():
        if not root.exists():
            raise DataError(
                f"{key}={root} does not exist; generate scenes there ({generation_command(root, n, seed)}) "
                f"or point {key} at your data (only the default set {default} is generated automatically)"
            )
        return root
    if is_complete(root, n):
        return root
    workers = max(1, min(int(workers or default_workers()), n))
    what = (
        "is incomplete (a generation was killed): completing" if root.exists() else "is missing: generating"
    )
    log.warning(
        "%s=%s %s the default synthetic set there (%d scenes, seed %d, %d worker process(es); the same as `%s`; "
        "roughly %d min). To use other data pass %s=/path/to/your/data%s.",
        key, root, what, n, seed, workers, generation_command(root, n, seed), max(1, round(n / (3.0 * workers) / 60)),
        key, " (a LabelMe folder: data=labelme data.root=...)" if key == "data.root" else "",
    )  # fmt: skip
    summary = generate(root, n, seed, workers=workers)
    if summary["failed"]:
        log.warning(
            "%d scene(s) were rejected after every re-draw: %s", len(summary["failed"]), summary["failed"]
        )
    log.info("%s=%s: the default set is ready (splits %s)", key, root, summary["splits"])
    return root


def prepare_data_config(data_cfg) -> None:
    """Training: ensure ``data.root`` (see ``ensure_data_root``), then drop the ``auto_generate`` marker from
    the node in place, so the data module is instantiated without it."""
    from omegaconf import OmegaConf, open_dict

    marker = data_cfg.get("auto_generate") if "auto_generate" in data_cfg else None
    marker = OmegaConf.to_container(marker, resolve=True) if marker is not None else None
    ensure_data_root(data_cfg.get("root"), marker, key="data.root")
    if "auto_generate" in data_cfg:
        with open_dict(data_cfg):
            data_cfg.pop("auto_generate")


def ensure_report_data(report_cfg, key: str = "report") -> None:
    """Evaluation: every node of ``report_cfg`` holding ``data_root`` + ``auto_generate`` (``report``,
    ``report.eval``) gets ``ensure_data_root``."""
    from omegaconf import DictConfig, OmegaConf

    if not isinstance(report_cfg, DictConfig):
        return
    if "data_root" in report_cfg and "auto_generate" in report_cfg:
        marker = report_cfg.get("auto_generate")
        marker = OmegaConf.to_container(marker, resolve=True) if marker is not None else None
        ensure_data_root(report_cfg.get("data_root"), marker, key=f"{key}.data_root")
    for k in report_cfg:
        if k == "auto_generate" or OmegaConf.is_interpolation(report_cfg, k):
            continue
        child = report_cfg._get_node(k)
        if isinstance(child, DictConfig):
            ensure_report_data(child, key=f"{key}.{k}")
