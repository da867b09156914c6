"""Shipped weights: every model in weights/ loads in onnxruntime and matches its card (inference.model_card), the
card records its provenance (training.provenance, make weights), where the runtime takes its models from
(inference.model_dir), fp16 conversion, and `make weights --dry-run`."""

import json
from pathlib import Path

import lightning as L
import numpy as np
import pytest
import torch
from omegaconf import OmegaConf

from inference.model_card import ModelCardError, check_model
from inference.model_dir import SHIPPED_DIR, required_cards, resolve_models_dir
from training.export import export
from training.grasp import GraspModule
from training.segmentation import SegmentationModule
from training.super_resolution import SuperResolutionModule
from training.weights import Plan, build, finalise_card, to_fp16

SHIPPED = ("srcnn", "yolo_easb", "iaffga", "iaffga_scene", "srcnn_original")
TINY_GRASP = {"_target_": "training.models.affga.AFFGANet", "depth": 18, "backbone_width": 0.125, "width": 0.0625}


def _sr_module():
    torch.manual_seed(0)
    net = OmegaConf.create({"_target_": "training.models.srcnn.ImprovedSRCNN", "d": 8, "s": 4, "m": 1})
    module = SuperResolutionModule(net, scale=2, export_name="srcnn")
    for p in module.net.parameters():
        p.data.add_(0.05 * torch.randn_like(p))
    module.card_extras = {"val_psnr_y": 30.1, "data_version": "synth/w12 (pairs@0123abcd; splits 7/2/1)"}
    return module.eval()


def _checkpoint_in_run(module, run: Path) -> Path:
    """``module`` saved as ``<run>/checkpoints/best-000.ckpt`` of a Hydra run with test metrics logged."""
    (run / "checkpoints").mkdir(parents=True)
    (run / ".hydra").mkdir()
    (run / ".hydra" / "overrides.yaml").write_text(
        "- model=srcnn\n- experiment=sr_default\n- data.root=data/synth/w12\n- ckpt_path=x/last.ckpt\n"
    )
    (run / "metrics.csv").write_text("epoch,step,test/psnr,test/psnr_gain,val/psnr\n0,10,,,30.1\n0,10,33.5,4.25,\n")
    state: dict = {}
    module.on_save_checkpoint(state)
    state.update(state_dict=module.state_dict(), hyper_parameters=dict(module.hparams),
                 **{"pytorch-lightning_version": L.__version__})  # fmt: skip
    ckpt = run / "checkpoints" / "best-000.ckpt"
    torch.save(state, ckpt)
    return ckpt


@pytest.fixture(scope="module")
def tiny_models(tmp_path_factory):
    """Untrained tiny models of the three tasks, exported with their cards."""
    d = tmp_path_factory.mktemp("tiny_models")
    ckpt = _checkpoint_in_run(_sr_module(), d / "run")
    paths = {"srcnn": export(ckpt, d / "models", name="srcnn")}
    torch.manual_seed(0)
    seg = SegmentationModule(net={"scale": "n", "head": "anchor"}, imgsz=64, export_size=(64, 96))
    card = seg.export_onnx(d / "models", "yolo_easb")
    (d / "models" / "yolo_easb.json").write_text(json.dumps(card))
    paths["yolo_easb"] = d / "models" / "yolo_easb.onnx"
    grasp = GraspModule(net=TINY_GRASP, size=64).eval()
    card = grasp.export_onnx(d / "models", "iaffga")
    (d / "models" / "iaffga.json").write_text(json.dumps(card))
    paths["iaffga"] = d / "models" / "iaffga.onnx"
    return paths


def test_every_task_passes_the_card_check(tiny_models):
    for name, path in tiny_models.items():
        card = check_model(path)
        assert card["task"] == {"srcnn": "super_resolution", "yolo_easb": "segmentation", "iaffga": "grasp"}[name]


def test_anchor_free_segmenter_passes_the_card_check(tmp_path):
    """The yolo_easb default head (no objectness column, one prediction per cell)."""
    torch.manual_seed(0)
    seg = SegmentationModule(net={"scale": "n", "head": "anchor_free"}, imgsz=64, export_size=(64, 96))
    card = seg.export_onnx(tmp_path, "yolo_easb")
    (tmp_path / "yolo_easb.json").write_text(json.dumps(card))
    assert check_model(tmp_path / "yolo_easb.onnx")["head"] == "anchor_free"
    card["objectness"] = True
    (tmp_path / "yolo_easb.json").write_text(json.dumps(card))
    with pytest.raises(ModelCardError, match="objectness True"):
        check_model(tmp_path / "yolo_easb.onnx")


def test_export_records_recipe_test_metrics_and_commit(tiny_models):
    card = json.loads(tiny_models["srcnn"].with_suffix(".json").read_text())
    assert card["recipe"] == "python -m training model=srcnn experiment=sr_default data.root=data/synth/w12"
    assert card["test_metrics"] == {"test/psnr": 33.5, "test/psnr_gain": 4.25}
    assert len(card["git_commit"]) == 40 and isinstance(card["git_dirty"], bool)
    with pytest.raises(ModelCardError, match="lacks.*'data'"):  # not finalised by make weights yet
        check_model(tiny_models["srcnn"], shipped=True)


def test_a_run_inside_the_repository_is_recorded_relative_to_it(tiny_models):
    from training.provenance import REPO, repo_relative

    assert Path(json.loads(tiny_models["srcnn"].with_suffix(".json").read_text())["run_dir"]).is_absolute()  # tmp
    assert repo_relative(REPO / "outputs" / "seg13" / "r90c_af") == "outputs/seg13/r90c_af"
    assert repo_relative(Path("/elsewhere/run")) == "/elsewhere/run"


def test_shipped_card_check_after_make_weights_finalises_it(tiny_models, tmp_path):
    import shutil

    for suffix in (".onnx", ".json"):
        shutil.copy(tiny_models["srcnn"].with_suffix(suffix), tmp_path / f"srcnn{suffix}")
    data = {"root": "data/synth/w12", "n_scenes": 3000, "seed": 12, "command": "python -m sim_datagen ..."}
    card = finalise_card(tmp_path / "srcnn.json", data, "fp32", "make weights")
    assert card["data"]["seed"] == 12 and card["precision"] == "fp32"
    assert check_model(tmp_path / "srcnn.onnx", shipped=True)["data_version"]


@pytest.mark.parametrize(
    "name, edit, message",
    [
        ("srcnn", lambda c: c["output"].update(name="hr"), "card 'lr'/'hr'"),
        ("srcnn", lambda c: c.update(scale=3), r"output shape \(1, 3, 48, 64\) .* != \(1, 3, 72, 96\)"),
        ("yolo_easb", lambda c: c.update(classes=c["classes"][:9]), "pred shape .* 9 classes"),
        ("yolo_easb", lambda c: c.update(input_size=[64, 64]), r"input shape \[3, 64, 96\] != card"),
        ("iaffga", lambda c: c["outputs"].update(width=[1, 1, 32, 32]), "output width shape"),
        ("iaffga", lambda c: c.update(task="detector"), "field 'task'"),
    ],
)
def test_card_mismatch_is_reported(tiny_models, tmp_path, name, edit, message):
    import shutil

    src = tiny_models[name]
    shutil.copy(src, tmp_path / src.name)
    card = json.loads(src.with_suffix(".json").read_text())
    edit(card)
    (tmp_path / src.with_suffix(".json").name).write_text(json.dumps(card))
    with pytest.raises(ModelCardError, match=message):
        check_model(tmp_path / src.name)


def test_missing_or_damaged_files_are_one_error(tiny_models, tmp_path):
    import shutil

    shutil.copy(tiny_models["srcnn"], tmp_path / "srcnn.onnx")
    with pytest.raises(ModelCardError, match="no model card srcnn.json"):
        check_model(tmp_path / "srcnn.onnx")
    shutil.copy(tiny_models["srcnn"].with_suffix(".json"), tmp_path / "srcnn.json")
    (tmp_path / "srcnn.onnx").write_bytes(b"not an onnx file")
    with pytest.raises(ModelCardError, match="onnxruntime cannot load it"):
        check_model(tmp_path / "srcnn.onnx")


def test_fp16_keeps_the_contract_and_the_numbers(tiny_models, tmp_path):
    import shutil

    for name in ("srcnn", "iaffga"):
        for suffix in (".onnx", ".json"):
            shutil.copy(tiny_models[name].with_suffix(suffix), tmp_path / f"{name}{suffix}")
        before = (tmp_path / f"{name}.onnx").stat().st_size
        diff = to_fp16(tmp_path / f"{name}.onnx")
        assert (tmp_path / f"{name}.onnx").stat().st_size < 0.75 * before
        assert 0 < diff < 0.05
        check_model(tmp_path / f"{name}.onnx")  # float32 inputs/outputs kept: the card still holds


def test_models_dir_resolution(tmp_path):
    cards = ["yolo_easb.json", "iaffga.json"]
    user, shipped = tmp_path / "models", tmp_path / "weights"
    for d in (user, shipped):
        d.mkdir()
    (shipped / "yolo_easb.json").write_text("{}")
    (shipped / "iaffga.json").write_text("{}")
    (user / "yolo_easb.json").write_text("{}")  # only one of the two cards: not used
    found = resolve_models_dir(None, cards, user, shipped)
    assert found.path == shipped and found.source == "weights" and "shipped" in found.describe()
    (user / "iaffga.json").write_text("{}")
    assert resolve_models_dir(None, cards, user, shipped).source == "models"
    given = resolve_models_dir(tmp_path / "elsewhere", cards, user, shipped)
    assert given.source == "given" and not given.found
    assert resolve_models_dir(None, ["srcnn.json"], user, shipped).source == "none"
    assert required_cards({"stages": {"sr": {"where": "frame"}, "segmentation": True}}) == [
        "iaffga.json", "yolo_easb.json", "srcnn.json",
    ]  # fmt: skip
    assert required_cards({"stages": {"sr": {"where": "off"}, "segmentation": False}}) == ["iaffga.json"]
    assert SHIPPED_DIR.name == "weights" and (SHIPPED_DIR / "README.md").is_file()


def test_inference_takes_the_shipped_folder_when_models_is_empty(tmp_path, monkeypatch):
    from fake_cell import FakeCell

    from inference.run import build_pipeline, load_config

    monkeypatch.chdir(tmp_path)  # no models/ here
    cell = FakeCell([("Amo", 0.0, 0.0, 0.0)])
    cfg = load_config(["perception=learned", "pipeline=grasp_only"])
    if (SHIPPED_DIR / "iaffga.json").is_file():
        assert build_pipeline(cfg, cell, cell.layout).models_dir.source == "weights"
    else:  # weights/ not committed yet: one error naming both folders and what to do
        with pytest.raises(ValueError, match=r"neither models/ nor the shipped weights/ holds \['iaffga.json'\]"):
            build_pipeline(cfg, cell, cell.layout)


def test_make_weights_dry_run_prints_every_step_and_resumes(tmp_path, capsys):
    plan = Plan(data=tmp_path / "w7", n_scenes=30, seed=7, runs=tmp_path / "runs", out=tmp_path / "weights")
    (plan.runs / "yolo_easb" / "checkpoints").mkdir(parents=True)
    (plan.runs / "yolo_easb" / "checkpoints" / "last.ckpt").write_bytes(b"")
    (plan.runs / "iaffga").mkdir(parents=True)
    (plan.runs / "iaffga" / "metrics.csv").write_text("step,test/rect_acc\n5,0.91\n")

    def never(*a, **k):
        raise AssertionError("a dry run ran a command")

    cmds = [" ".join(c[1:]) for c in build(plan, dry_run=True, run=never)]
    assert cmds[0] == (f"-m sim_datagen -m out={plan.data} n_scenes=30 seed=7 shard_id=range(0,2) num_shards=2 "
                       "hydra/launcher=joblib")  # fmt: skip
    assert "-m training model=srcnn experiment=sr_default" in cmds[1] and f"data.root={plan.data}" in cmds[1]
    assert "model=yolo_easb experiment=seg_recipe90" in cmds[2] and cmds[2].endswith("last.ckpt")  # resumed
    assert not any(c.endswith("experiment=grasp_cpu") or "experiment=grasp_cpu data.root" in c for c in cmds)  # finished
    assert "model=iaffga experiment=grasp_cpu data.form=scene" in cmds[3]  # Table 4's scene-trained net
    assert "model=srcnn_original experiment=sr_default trainer.max_time=null" in cmds[4]  # the SR claims' baseline
    assert [c.split()[1] for c in cmds[5:]] == ["training.export"] * 5
    out = capsys.readouterr().out
    assert "train iaffga:" in out and "is finished" in out and f"copied into {plan.out}/" in out
    assert not plan.out.exists()


def test_shipped_weights_load_and_match_their_cards():
    """weights/ holds the five shipped models, each loads in onnxruntime and matches its card (with provenance).
    Fails until the weights are committed (`make weights`)."""
    missing = [f"{n}{s}" for n in SHIPPED for s in (".onnx", ".json") if not (SHIPPED_DIR / f"{n}{s}").is_file()]
    assert not missing, f"weights/ lacks {missing}: run `make weights` and commit weights/"
    for onnx in sorted(SHIPPED_DIR.glob("*.onnx")):
        card = check_model(onnx, shipped=True)
        assert not Path(card.get("run_dir", "")).is_absolute(), f"{onnx.stem}.json: run_dir must be repo-relative"
    total_mb = sum(p.stat().st_size for p in SHIPPED_DIR.iterdir() if p.is_file()) / 2**20
    assert total_mb <= 40.0, f"weights/ holds {total_mb:.1f} MB (limit 40 MB: make weights --fp16 always)"
    assert np.isfinite(total_mb)


@pytest.mark.parametrize("fp16", ["auto", "always"])
def test_make_weights_from_a_trained_checkpoint_installs_a_checked_model(tmp_path, fp16, capsys):
    """--checkpoint srcnn=PATH: no data or training step; export, card finalised, fp16 when asked, installed."""
    from datasets.splits import split_files_digest
    from training.export import main as export_main

    (tmp_path / "data" / "splits").mkdir(parents=True)
    for split in ("train", "val", "test"):
        (tmp_path / "data" / "splits" / f"{split}.txt").write_text(f"scene_{split}\n")
    module = _sr_module()
    module.card_extras["data_version"] = f"data (pairs@{split_files_digest(tmp_path / 'data')}; splits 1/1/1)"
    ckpt = _checkpoint_in_run(module, tmp_path / "run")
    plan = Plan(data=tmp_path / "data", n_scenes=3000, seed=0, runs=tmp_path / "runs", out=tmp_path / "weights",
                fp16=fp16, models=("srcnn",), checkpoints={"srcnn": ckpt})  # fmt: skip
    ran = []

    def in_process(cmd, check):
        assert cmd[1:3] == ["-m", "training.export"]
        ran.append(cmd)
        export_main(cmd[3:])

    build(plan, run=in_process)
    assert len(ran) == 1 and f"checkpoint={ckpt}" in ran[0]
    card = check_model(tmp_path / "weights" / "srcnn.onnx", shipped=True)
    assert card["data"]["seed"] == 0 and card["data"]["n_scenes"] == 3000
    assert card["data"]["command"].startswith(f"python -m sim_datagen -m out={plan.data} n_scenes=3000 seed=0")
    assert card["precision"] == ("fp16" if fp16 == "always" else "fp32")
    assert ("fp16_max_abs_diff" in card) is (fp16 == "always")
    assert "weights/: srcnn.onnx, srcnn.json" in capsys.readouterr().out.replace(str(tmp_path) + "/", "")


def test_make_weights_refuses_a_data_record_that_is_not_the_training_set(tmp_path):
    from datasets.errors import ConfigError
    from training.export import main as export_main

    ckpt = _checkpoint_in_run(_sr_module(), tmp_path / "run")  # data_version: synth/w12 (pairs@0123abcd; ...)
    (tmp_path / "v2" / "splits").mkdir(parents=True)
    plan = Plan(data=tmp_path / "v2", seed=0, runs=tmp_path / "runs", out=tmp_path / "weights", models=("srcnn",),
                checkpoints={"srcnn": ckpt})  # fmt: skip
    with pytest.raises(ConfigError, match=r"--data .*v2: srcnn was trained on synth/w12"):
        build(plan, run=lambda cmd, check: export_main(cmd[3:]))
    assert not (tmp_path / "weights").exists()
