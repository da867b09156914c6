"""The first command works: a missing default synthetic set is generated on first use (sim_datagen/default_set.py),
a missing root the user chose is one error naming the key; every default config reads the same default set."""

import json
import logging
import shutil
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir

from datasets.errors import DataError
from sim_datagen.default_set import (
    MARKER,
    ensure_data_root,
    ensure_report_data,
    is_complete,
    prepare_data_config,
)

CONF = str(Path(__file__).resolve().parents[1] / "conf")
TRAIN_MODELS = ("yolo_easb", "yolov5_seg", "srcnn", "srcnn_original", "iaffga", "affga", "grconvnet")
REPORTS = ("segmentation", "super_resolution", "grasp", "seg_ablation")


def _compose(name: str, overrides: list[str]):
    with initialize_config_dir(config_dir=CONF, version_base="1.3"):
        return compose(config_name=name, overrides=overrides, return_hydra_config=True)


def _tiny_default(root: Path) -> list[str]:
    """The default set shrunk to 3 scenes at ``root`` (the monkeypatched default size)."""
    return [
        f"paths.synth_default.root={root}",
        "paths.synth_default.n_scenes=3",
        "paths.synth_default.seed=0",
    ]


@pytest.fixture(scope="module")
def generated(tmp_path_factory):
    """A missing default root, generated through the training config as `python -m training` does it."""
    root = tmp_path_factory.mktemp("default") / "synth" / "v2"
    cfg = _compose("train", ["model=yolo_easb", *_tiny_default(root)])
    assert Path(cfg.data.root) == root and not root.exists()
    prepare_data_config(cfg.data)
    assert "auto_generate" not in cfg.data  # the data module is built without the marker
    return root


def test_missing_default_root_is_generated_with_the_cli_scenes(generated):
    assert is_complete(generated, 3)
    ids = sorted(p.name for p in generated.glob("scene_*"))
    assert ids == ["scene_000000", "scene_000001", "scene_000002"]
    for sid in ids:
        assert (generated / sid / "rgb.png").is_file() and (generated / sid / f"{sid}.json").is_file()
    listed = sum(
        len((generated / "splits" / f"{s}.txt").read_text().split()) for s in ("train", "val", "test")
    )
    assert listed == 3
    record = json.loads((generated / MARKER).read_text())
    assert record["n_scenes"] == 3 and record["seed"] == 0 and record["failed"] == []
    assert record["command"].endswith(f"out={generated} n_scenes=3 seed=0")
    meta = json.loads((generated / "scene_000001" / "meta.json").read_text())
    assert meta["seed"] == 0  # the seed of `python -m sim_datagen ... seed=0`


def test_complete_default_set_is_used_as_is(generated, caplog):
    stamp = (generated / "splits" / "train.txt").stat().st_mtime_ns
    with caplog.at_level(logging.INFO, logger="sim_datagen"):
        ensure_data_root(generated, {"root": str(generated), "n_scenes": 3, "seed": 0})
    assert not caplog.records  # nothing generated, nothing logged
    assert (generated / "splits" / "train.txt").stat().st_mtime_ns == stamp


def test_a_killed_generation_is_not_taken_for_a_complete_set(generated, tmp_path):
    partial = tmp_path / "v2"
    shutil.copytree(generated, partial)
    shutil.rmtree(partial / "splits")  # a first run killed before its split files were written
    assert not is_complete(partial, 3)
    shutil.copytree(generated / "splits", partial / "splits")
    shutil.rmtree(partial / "scene_000002")
    assert is_complete(
        partial, 3
    )  # the splits are only read: the scene folders are the data module's business
    assert not is_complete(partial, 4)  # a larger default than what is on disk: resumed on next use


def test_explicit_missing_root_stays_an_error_naming_data_root(generated, tmp_path):
    mine = tmp_path / "my_photos"
    cfg = _compose("train", ["model=yolo_easb", *_tiny_default(generated), f"data.root={mine}"])
    with pytest.raises(DataError, match=r"data\.root=.*my_photos does not exist"):
        prepare_data_config(cfg.data)
    assert not mine.exists()
    cfg = _compose("eval", ["report=segmentation", *_tiny_default(generated), f"report.data_root={mine}"])
    with pytest.raises(DataError, match=r"report\.data_root=.*my_photos does not exist"):
        ensure_report_data(cfg.report)
    cfg = _compose(
        "eval", ["report=seg_ablation", *_tiny_default(generated), f"report.eval.data_root={mine}"]
    )
    with pytest.raises(DataError, match=r"report\.eval\.data_root=.*my_photos does not exist"):
        ensure_report_data(cfg.report)


def test_generation_off_leaves_the_error_to_the_data_module(tmp_path):
    cfg = _compose("train", ["model=yolo_easb", "data=labelme", f"data.root={tmp_path / 'x'}"])
    prepare_data_config(cfg.data)  # data=labelme: auto_generate null, nothing created, no error here
    assert not (tmp_path / "x").exists()


@pytest.mark.parametrize("model", TRAIN_MODELS)
def test_every_training_default_reads_the_default_set(model):
    cfg = _compose("train", [f"model={model}", "paths.root_dir=/proj"])
    assert cfg.data.root == cfg.data.auto_generate.root == cfg.paths.synth_default.root
    assert cfg.data.root == "/proj/data/synth/v2" and cfg.paths.synth_default.n_scenes == 3000


@pytest.mark.parametrize("report", REPORTS)
def test_every_report_default_reads_the_default_set(report):
    rc = _compose("eval", [f"report={report}", "paths.root_dir=/proj"]).report
    node = rc.eval if report == "seg_ablation" else rc
    assert node.data_root == node.auto_generate.root and node.data_root == "/proj/data/synth/v2"


def test_first_training_command_runs_on_the_generated_default_set(generated, tmp_path):
    """`python -m training model=srcnn experiment=sr_default` (fast_dev_run) on the generated default set: the LR
    is re-made from rgb.png: a share of the images clean, the rest blurred AND noisy as the generator makes them
    (conf/datagen.yaml lowres); the marker never reaches the data module."""
    from omegaconf import open_dict

    from training.train import train

    cfg = _compose(
        "train",
        ["model=srcnn", "experiment=sr_default", *_tiny_default(generated), "+trainer.fast_dev_run=true",
         "data.patch_size=16", "data.batch_size=2", "data.max_val_images=1", "logger=csv", "callbacks=none"],
    )  # fmt: skip
    with open_dict(cfg):
        cfg.paths.root_dir = cfg.paths.output_dir = str(tmp_path)
        cfg.task_name, cfg.model_name = "test_srcnn", "srcnn"
    assert cfg.data.lr_source == "degrade" and cfg.data.clean_fraction > 0
    assert list(cfg.data.blur_sigma) == [0.5, 1.2] and list(cfg.data.noise_sigma) == [1.0, 4.0]
    metrics = train(cfg)
    assert "auto_generate" not in cfg.data and "train/loss" in " ".join(metrics)
