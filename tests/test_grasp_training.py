"""fast_dev_run of IAFFGA / AFFGA / GR-ConvNet through the Hydra config, ONNX export parity, the detector."""

import json
from pathlib import Path

import numpy as np
import pytest
import torch
from hydra import compose, initialize_config_dir
from omegaconf import open_dict

from tests.grasp_scenes import make_grasp_scenes
from training.train import train

CONF = str(Path(__file__).resolve().parents[1] / "conf")
TINY = ["model.recipe_net.AFFGANet.backbone_width=0.125", "model.recipe_net.AFFGANet.width=0.0625",
        "model.recipe_net.GRConvNet.channels=4"]  # fmt: skip


@pytest.fixture(scope="module")
def root(tmp_path_factory):
    return make_grasp_scenes(tmp_path_factory.mktemp("grasp_train") / "set", n=5)


def _cfg(model, root, out, extra=()):
    with initialize_config_dir(config_dir=CONF, version_base="1.3"):
        cfg = compose(
            config_name="train",
            overrides=[f"model={model}", "experiment=grasp_cpu", f"data.root={root}", "data.size=64", "data.batch_size=2",
                       "data.num_workers=0", "trainer.max_time=null", *TINY, *extra],
        )  # fmt: skip
    with open_dict(cfg):
        cfg.paths.root_dir = str(out)
        cfg.paths.output_dir = str(out)
        cfg.task_name = f"test_{model}"
        cfg.model_name = model
    return cfg


@pytest.mark.parametrize("model,loss", [("iaffga", "focal"), ("affga", "bce"), ("grconvnet", None)])
def test_fast_dev_run(tmp_path, root, model, loss):
    cfg = _cfg(model, root, tmp_path / "run", ["+trainer.fast_dev_run=true"])
    if loss:
        assert cfg.model.loss.kind == loss and cfg.model.loss.alpha == 0.25 and cfg.model.loss.gamma == 2.0
        assert cfg.model.net.depth == 101 and cfg.model.net.angle_bins == 120  # the paper's defaults
    assert cfg.data.target_maps == ("grconv" if model == "grconvnet" else "aga")
    metrics = train(cfg)
    assert np.isfinite(metrics["train/loss"]) and 0.0 <= metrics["val/rect_acc"] <= 1.0


@pytest.fixture(scope="module")
def exported(tmp_path_factory, root):
    from training.export import export

    out = tmp_path_factory.mktemp("grasp_export")
    cfg = _cfg("iaffga", root, out / "run", ["++trainer.max_steps=2", "trainer.val_check_interval=2", "test=false"])
    train(cfg)
    onnx = export(out / "run" / "checkpoints" / "last.ckpt", out / "models")
    return onnx


def test_onnx_matches_torch_and_the_card(exported):
    from training.export import load_module

    card = json.loads(exported.with_suffix(".json").read_text())
    assert card["input"]["shape"] == [1, 3, 64, 64] and card["input"]["fill"] == 0 and card["angle_bins"] == 36  # grasp_cpu
    assert card["width_scale"] == 200.0 and card["input"]["form"] == "crop" and card["data_version"]
    import onnxruntime as ort

    module = load_module(Path(card["checkpoint"]))
    x = torch.randn(1, 3, 64, 64)
    ref = module.predict_maps(x)
    sess = ort.InferenceSession(str(exported), providers=["CPUExecutionProvider"])
    outs = dict(zip([o.name for o in sess.get_outputs()], sess.run(None, {"image": x.numpy()})))
    for name in ("confidence", "angle", "width"):
        np.testing.assert_allclose(outs[name], ref[name], atol=1e-4, rtol=1e-3)


def test_detector_no_graspable_region_and_full_frame_pixels(exported, root):
    from datasets.grasp_data import read_rgb
    from inference import GraspDetector
    from inference.grasp_pose import Grasp2D

    det = GraspDetector.from_card(exported.with_suffix(".json"), threads=1)
    det.decode_cfg["threshold"] = 0.0  # an untrained net: any peak is a grasp
    rgb = read_rgb(root / "scene_000000" / "rgb.png")
    empty = det.detect_on_target(rgb, np.zeros(rgb.shape[:2], bool))
    assert not empty and "empty" in empty.reason
    border = np.zeros(rgb.shape[:2], bool)
    border[:5, 10:20] = True
    assert "border" in det.detect_on_target(rgb, border).reason
    mask = np.zeros(rgb.shape[:2], bool)
    mask[50:70, 30:60] = True
    (g,) = det.detect_on_target(rgb, mask)
    assert isinstance(g, Grasp2D) and 45 - 32 <= g.center_px[0] <= 45 + 32 and 60 - 32 <= g.center_px[1] <= 60 + 32
    assert len(det.detect_on_scene(rgb, top_k=2)) >= 1


def test_context_form_trains_exports_and_detects(tmp_path, root):
    """data.context_px > 0 (the target in context + a mask channel): a 4-channel net, a card that says so, and a
    detector that builds the same input (ONNX = torch on it)."""
    from datasets.grasp_crop import isolate_target, network_input
    from datasets.grasp_data import read_rgb
    from inference import GraspDetector
    from training.export import export, load_module

    cfg = _cfg("iaffga", root, tmp_path / "run", ["data.context_px=8", "++trainer.max_steps=2",
                                                  "trainer.val_check_interval=2", "test=false"])  # fmt: skip
    train(cfg)
    onnx = export(tmp_path / "run" / "checkpoints" / "last.ckpt", tmp_path / "models")
    card = json.loads(onnx.with_suffix(".json").read_text())
    assert card["input"]["shape"] == [1, 4, 64, 64] and card["input"]["context_px"] == 8
    assert card["input"]["channels"] == "rgb+mask"
    det = GraspDetector.from_card(onnx.with_suffix(".json"), threads=1)
    rgb = read_rgb(root / "scene_000000" / "rgb.png")
    mask = np.zeros(rgb.shape[:2], bool)
    mask[50:70, 30:60] = True
    crop = isolate_target(rgb, mask, 64, 0, context_px=8)
    ref = load_module(Path(card["checkpoint"])).predict_maps(torch.from_numpy(network_input(crop.image, mask=crop.mask))[None])
    np.testing.assert_allclose(det.raw(crop.image, mask=crop.mask)["confidence"], ref["confidence"][0], atol=1e-4)
    with pytest.raises(ValueError, match="pass mask="):
        det.raw(crop.image)
    from evaluation.reports.grasp import time_detector  # report=grasp's fps figure on a context-form model

    speed = time_detector(det, root, "train", 2, repeats=1)
    assert speed["n"] >= 1 and speed["ms_network"] > 0


def test_rgbd_context_form_trains_exports_and_is_scored_with_depth(tmp_path, root):
    """experiment=grasp_rgbd_context's input (the target in context + depth + the mask channel): a 5-channel net,
    a card that says rgbd+mask, and report=grasp's scoring and timing hand the detector the scene's depth."""
    from evaluation.reports.grasp import score_targets, time_detector
    from inference import GraspDetector
    from training.export import export

    cfg = _cfg("iaffga", root, tmp_path / "run", ["data.context_px=8", "data.depth=true", "++trainer.max_steps=2",
                                                  "trainer.val_check_interval=2", "test=false"])  # fmt: skip
    train(cfg)
    onnx = export(tmp_path / "run" / "checkpoints" / "last.ckpt", tmp_path / "models")
    card = json.loads(onnx.with_suffix(".json").read_text())
    assert card["input"]["shape"] == [1, 5, 64, 64] and card["input"]["channels"] == "rgbd+mask"
    det = GraspDetector.from_card(onnx.with_suffix(".json"), threads=1)
    records = score_targets(det, root, "train", None)
    assert records and all(r["category"] in ("positive", "no_positive") for r in records)
    assert time_detector(det, root, "train", 2, repeats=1)["n"] >= 1


def test_card_that_does_not_match_the_onnx_is_a_clear_error(exported, tmp_path):
    from inference.grasp_detector import GraspCardError, GraspDetector

    card = json.loads(exported.with_suffix(".json").read_text())
    card["input"]["shape"] = [1, 4, 64, 64]
    card["onnx"] = str(exported)
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(card))
    with pytest.raises(GraspCardError, match="input shape"):
        GraspDetector.from_card(bad)
    with pytest.raises(GraspCardError, match="no such model card"):
        GraspDetector.from_card(tmp_path / "missing.json")


def test_the_lr_schedule_follows_a_step_budget():
    """A run budgeted by trainer.max_steps (the Table 3 study) halves its lr at those fractions of the steps,
    not of max_epochs (which a step budget never reaches)."""
    from types import SimpleNamespace

    from training.grasp import GraspModule

    def trainer(step, max_steps):
        loop = SimpleNamespace(epoch_loop=SimpleNamespace(batch_progress=SimpleNamespace(
            current=SimpleNamespace(ready=step))))  # fmt: skip
        return SimpleNamespace(current_epoch=0, fit_loop=loop, num_training_batches=1000, max_epochs=500,
                               callbacks=[], max_steps=max_steps, global_step=step)  # fmt: skip

    assert GraspModule.progress(SimpleNamespace(trainer=trainer(450, 1800))) == 0.25
    assert GraspModule.progress(SimpleNamespace(trainer=trainer(450, -1))) == 450 / 1000 / 500  # epochs only


def test_a_study_run_trained_in_pieces_counts_every_piece(tmp_path):
    """Table 3's train minutes come from the run's metrics.csv, whose ``time/wall_min`` a resumed fit continues."""
    from evaluation.reports.grasp_study import fit_minutes

    assert fit_minutes(tmp_path, 3.0) == 3.0  # no metrics.csv: the caller's clock
    (tmp_path / "metrics.csv").write_text(
        "epoch,step,time/wall_min,val/rect_acc\n0,299,10.5,0.7\n0,300,,\n1,599,42.25,0.8\n1,600,,\n"
    )
    assert fit_minutes(tmp_path, 3.0) == 42.25


def test_a_study_run_of_another_budget_is_refused_naming_its_folder(tmp_path):
    """Table 3 averages only runs of the configured budget: a cached run trained under another one raises."""
    from datasets.errors import ConfigError
    from evaluation.reports.grasp_study import check_budget

    budget = ["experiment=grasp_cpu", "++trainer.max_steps=5400"]
    check_budget(tmp_path, budget)  # nothing trained yet
    (tmp_path / "trained.json").write_text(json.dumps({"overrides": ["model=affga", *budget, "seed=0"]}))
    check_budget(tmp_path, budget)
    (tmp_path / "trained.json").write_text(json.dumps({"overrides": ["experiment=grasp_cpu", "++trainer.max_steps=1800"]}))
    with pytest.raises(ConfigError, match=f"{tmp_path}.*max_steps=5400"):
        check_budget(tmp_path, budget)


def test_a_study_only_call_keeps_the_folders_main_model_scores(tmp_path):
    """Training Table 3 in pieces into the paper report's grasp folder keeps its scores of the shipped model,
    but never those of another data set or split."""
    from evaluation.reports.grasp import earlier_main

    path = tmp_path / "grasp.json"
    assert earlier_main(path, {"data_root": "d", "split": "test"}) == {}
    path.write_text(json.dumps({"data_root": "d", "split": "test", "main": {"rect_acc": 0.9}}))
    assert earlier_main(path, {"data_root": "d", "split": "test"}) == {"main": {"rect_acc": 0.9}}
    assert earlier_main(path, {"data_root": "other", "split": "test"}) == {}
    path.write_text("{not json")
    assert earlier_main(path, {"data_root": "d", "split": "test"}) == {}


def test_a_study_run_is_trained_by_one_process_at_a_time(tmp_path):
    """Several processes share one report folder: a run another live process holds is skipped; a lock whose
    process is gone is taken over; releasing leaves no lock."""
    import os
    import subprocess
    import sys

    from evaluation.reports.run_lock import claim_run, release_run

    run = tmp_path / "runs" / "iaffga_s1"
    assert claim_run(run) == 0 and (run / ".lock").read_text() == str(os.getpid())
    assert claim_run(run) == 0  # our own lock: still ours
    release_run(run)
    assert not (run / ".lock").exists()
    holder = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(30)"])
    try:
        (run / ".lock").write_text(str(holder.pid))
        assert claim_run(run) == holder.pid  # a live process holds it
    finally:
        holder.kill()
        holder.wait()
    assert claim_run(run) == 0  # its process is gone: taken over
    release_run(run)


def test_a_study_run_trained_on_other_grasp_labels_is_refused_naming_its_folder(tmp_path):
    """A data set relabelled half-way through the study (denser candidates) would mix label sets in Table 3."""
    import json

    from datasets.errors import ConfigError
    from evaluation.reports.grasp_study import check_labels, label_fingerprint

    root = tmp_path / "set"
    (root / "splits").mkdir(parents=True)
    (root / "datagen_config.yaml").write_text("grasps:\n  n_along: 3\n")
    (root / "splits" / "train.txt").write_text("scene_a\nscene_b\n")
    for sid, extra in (("scene_a", {}), ("scene_b", {"grasp_candidates": {"n_along": 7}})):
        (root / sid).mkdir()
        (root / sid / "meta.json").write_text(json.dumps({"grasp_labels": 2, **extra}))
    assert label_fingerprint(root) == {"v2 n_along=3": 1, "v2 n_along=7": 1}
    run = tmp_path / "runs" / "iaffga_s0"
    run.mkdir(parents=True)
    check_labels(run, label_fingerprint(root))  # nothing trained yet
    (run / "trained.json").write_text(json.dumps({"labels": {"v2 n_along=3": 2}}))
    with pytest.raises(ConfigError, match=r"iaffga_s0 was trained on grasp labels"):
        check_labels(run, label_fingerprint(root))
    check_labels(run, {"v2 n_along=3": 2100})  # the same labels, another count of scenes: the same set
