"""Reliability: regression tests of the crashes issue 11 found (JSON bombs, zero-length moves, damaged model files,
checkpoints, scene files, resumed logs) and a fast, bounded subset of ``python -m evaluation.reliability``."""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import cv2
import numpy as np
import pytest

from datasets.errors import ConfigError, DataError
from datasets.labelme import load_labelme, load_labelme_folder
from evaluation.reliability.labelme_cases import base_image, good_doc, png_bytes

BOMB = "[" * 100_000 + "]" * 100_000


def _good_folder(tmp_path: Path, n: int = 2) -> Path:
    for i in range(n):
        (tmp_path / f"good_{i}.png").write_bytes(png_bytes(base_image(seed=i)))
        (tmp_path / f"good_{i}.json").write_text(json.dumps(good_doc(f"good_{i}.png")))
    return tmp_path


# --- the two crashes of the issue ------------------------------------------------------------------------
def test_nested_array_bomb_is_one_bad_file_and_the_others_load(tmp_path):
    folder = _good_folder(tmp_path)
    (folder / "bomb.json").write_text(BOMB)
    with pytest.raises(DataError, match=r"bomb\.json: the LabelMe file is nested too deeply"):
        load_labelme(folder / "bomb.json")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        report = load_labelme_folder(folder)
    assert [p.name for p, _ in report.bad] == ["bomb.json"] and "bomb.json" in report.bad[0][1]
    assert sorted(s.json_path.name for s in report.samples) == ["good_0.json", "good_1.json"]


@pytest.mark.parametrize(
    "text, match",
    [
        ('{"a":' * 100_000 + "1" + "}" * 100_000, "nested too deeply"),
        ('{"shapes": [], "imageHeight": 1' + "0" * 5000 + "}", "cannot be parsed"),
        ("", "malformed JSON"),
    ],
)
def test_json_holes_are_data_errors_naming_the_file(tmp_path, text, match):
    p = tmp_path / "odd.json"
    p.write_text(text)
    with pytest.raises(DataError, match=rf"odd\.json.*{match}"):
        load_labelme(p)


def test_a_folder_named_json_and_utf16_are_data_errors(tmp_path):
    from datasets.json_io import read_json

    (tmp_path / "dir.json").mkdir()
    with pytest.raises(DataError, match=r"dir\.json: .* is a folder"):
        read_json(tmp_path / "dir.json")
    (tmp_path / "u16.json").write_bytes(json.dumps({"a": 1}).encode("utf-16"))
    with pytest.raises(DataError, match=r"u16\.json: .* not UTF-8"):
        read_json(tmp_path / "u16.json")


def test_points_must_be_numbers_not_strings(tmp_path):
    _good_folder(tmp_path, 1)
    doc = good_doc("good_0.png")
    doc["shapes"][0]["points"] = [["5", "5"], ["30", "6"], ["28", "30"]]
    (tmp_path / "s.json").write_text(json.dumps(doc))
    with pytest.raises(DataError, match=r"s\.json: shape 0 .*'points' must be a non-empty list of \[x, y\] numbers"):
        load_labelme(tmp_path / "s.json")


def test_unknown_label_beside_a_non_string_label_is_a_data_error(tmp_path):
    _good_folder(tmp_path, 1)
    doc = good_doc("good_0.png")
    doc["shapes"][0]["label"], doc["shapes"][1]["label"] = "Aspirin", {"a": 1}  # found by the fuzzer
    (tmp_path / "u.json").write_text(json.dumps(doc))
    with pytest.raises(DataError, match=r"u\.json: shape 0 .*'Aspirin' is not in the class map"):
        load_labelme(tmp_path / "u.json")


def test_16bit_grey_image_is_scaled_with_a_warning(tmp_path):
    img = (np.arange(48 * 64).reshape(48, 64) * 20).astype(np.uint16)
    cv2.imwrite(str(tmp_path / "g16.png"), img)
    (tmp_path / "g16.json").write_text(json.dumps(good_doc("g16.png")))
    with pytest.warns(UserWarning, match=r"g16\.png.*16-bit image, scaled to 8 bits"):
        s = load_labelme(tmp_path / "g16.json", load_image=True)
    np.testing.assert_array_equal(s.image[..., 0], np.round(img / 257.0).astype(np.uint8))


@pytest.fixture(scope="module")
def planners():
    from inference.planner.planner import Planner, load_config

    return {name: Planner.from_config(load_config(name)) for name in ("ipso", "pso", "exact")}


@pytest.mark.parametrize("name", ["ipso", "pso", "exact"])
@pytest.mark.parametrize("eps", [0.0, 1e-300, 1e-12])
def test_zero_and_nearly_zero_moves_pass_the_exact_check(planners, name, eps):
    from inference.planner import check
    from inference.planner.planner import HOLD_DURATION_S

    planner = planners[name]
    q = np.array([0.1, -1.0, 1.2, -0.5, 0.3, 0.0])
    wp = np.tile(q, (4, 1)) + np.arange(4)[:, None] * eps
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no division by zero anywhere
        traj = planner.plan(wp)
        pos, vel, acc = traj.sample(np.linspace(0.0, traj.duration, 50))
    assert check(traj, planner.limits, planner.tcp).ok and traj.duration > 0
    assert np.isfinite(pos).all() and np.abs(vel).max() < 1e-3 and np.allclose(pos[-1], wp[3], atol=1e-9)
    if eps <= 1e-200:
        assert traj.duration == pytest.approx(HOLD_DURATION_S) and np.abs(vel).max() < 1e-190
        assert planner.last.total_time == pytest.approx(HOLD_DURATION_S)


@pytest.mark.parametrize("name", ["ipso", "exact"])
def test_waypoints_on_the_joint_limit_are_a_planning_error(planners, name):
    from inference.planner.planner import PlanningError

    lim = planners[name].limits
    q = np.zeros((4, 6))
    q[1, 0] = q[2, 0] = lim.position_max[0]
    q[3, 0] = 0.5
    with pytest.raises(PlanningError, match="planner: .*position limits"):
        planners[name].plan(q)


# --- model files and checkpoints ------------------------------------------------------------------------
def test_damaged_model_cards_and_onnx_are_data_errors(tmp_path):
    from inference.segmenter import Segmenter
    from inference.super_resolution import SuperResolver

    card = {"task": "segmentation", "classes": ["Amo"], "input_size": [64, 64], "nm": 32, "strides": [8, 16, 32]}
    for name, text in [("bomb", BOMB), ("list", "[1]"), ("nm", json.dumps(dict(card, nm="x"))),
                       ("norm", json.dumps(dict(card, normalisation={"mean": [0, 0], "std": [1, 1]})))]:  # fmt: skip
        (tmp_path / f"{name}.json").write_text(text)
        (tmp_path / f"{name}.onnx").write_bytes(b"\x08\x07")
        with pytest.raises(DataError, match=rf"{name}\.json"):
            Segmenter.from_card(tmp_path / f"{name}.onnx")
        with pytest.raises(DataError, match=rf"{name}\.json"):
            SuperResolver(tmp_path / f"{name}.onnx")
    (tmp_path / "trunc.json").write_text(json.dumps(card))
    (tmp_path / "trunc.onnx").write_bytes(b"\x08\x07\x12\x04garbage")
    with pytest.raises(DataError, match=r"trunc\.onnx: not a loadable ONNX model"):
        Segmenter.from_card(tmp_path / "trunc.onnx")
    sr = {"task": "super_resolution", "scale": 2, "channels": "rgb"}
    for name, c in [("scale", dict(sr, scale="two")), ("chan", dict(sr, channels="bgr")), ("noscale", {"task": "super_resolution"})]:
        (tmp_path / f"{name}.json").write_text(json.dumps(c))
        (tmp_path / f"{name}.onnx").write_bytes(b"")
        with pytest.raises(DataError, match=rf"{name}\.json: field"):
            SuperResolver(tmp_path / f"{name}.onnx")


def test_damaged_or_foreign_checkpoints_are_config_errors(tmp_path):
    import torch

    from training.export import load_module, read_checkpoint

    torch.save({"state_dict": {"w": torch.zeros(2)}, "pharmagrasp_class": "os.system", "hyper_parameters": {}},
               tmp_path / "evil.ckpt")  # fmt: skip
    data = (tmp_path / "evil.ckpt").read_bytes()
    (tmp_path / "half.ckpt").write_bytes(data[: len(data) // 2])
    (tmp_path / "empty.ckpt").write_bytes(b"")
    torch.save([1, 2], tmp_path / "list.ckpt")
    for name, match in [("half", "not a readable torch checkpoint"), ("empty", "not a readable torch checkpoint"),
                        ("list", "holds no Lightning 'state_dict'")]:  # fmt: skip
        with pytest.raises(ConfigError, match=rf"{name}\.ckpt.* {match}"):
            read_checkpoint(tmp_path / f"{name}.ckpt")
    with pytest.raises(ConfigError, match=r"evil\.ckpt: pharmagrasp_class 'os.system' is not a PharmaGrasp"):
        load_module(tmp_path / "evil.ckpt")


# --- scene files -------------------------------------------------------------------------------------------
def test_depth_and_meta_readers(tmp_path):
    from datasets.scene_io import read_depth_png, read_meta, read_rgb_png

    depth = np.full((48, 64), 600, np.uint16)
    depth[0, 0] = 0
    cv2.imwrite(str(tmp_path / "d.png"), depth)
    d = read_depth_png(tmp_path / "d.png", (48, 64))
    assert d.dtype == np.float32 and np.isnan(d[0, 0]) and d[1, 1] == pytest.approx(0.6)
    cv2.imwrite(str(tmp_path / "d8.png"), (depth // 256).astype(np.uint8))
    with pytest.raises(DataError, match=r"d8\.png: a uint8 image; depth\.png must be uint16"):
        read_depth_png(tmp_path / "d8.png")
    with pytest.raises(DataError, match=r"d\.png: image is 64x48 .* scene is 32x24"):
        read_depth_png(tmp_path / "d.png", (24, 32))
    cv2.imwrite(str(tmp_path / "z.png"), np.zeros((4, 4), np.uint16))
    with pytest.warns(UserWarning, match=r"z\.png: no valid depth pixel"):
        assert np.isnan(read_depth_png(tmp_path / "z.png")).all()
    cv2.imwrite(str(tmp_path / "grey.png"), np.zeros((4, 4), np.uint8))
    with pytest.raises(DataError, match=r"grey\.png: a grey image"):
        read_rgb_png(tmp_path / "grey.png")
    (tmp_path / "meta.json").write_text(BOMB)
    with pytest.raises(DataError, match=r"meta\.json: the meta\.json is nested too deeply"):
        read_meta(tmp_path / "meta.json")
    meta = {"scene_id": "s", "width": 64, "height": 48, "camera": {"K": np.eye(3).tolist(), "T_world_cam": np.eye(4).tolist()},
            "instances": [{"group_id": 1, "class": "Amo", "grasps": [{"center_px": [1, 2], "angle_rad": float("nan"),
                                                                      "width_px": 3, "jaw_size_px": 2}]}]}  # fmt: skip
    (tmp_path / "meta.json").write_text(json.dumps(meta))
    with pytest.raises(DataError, match=r"meta\.json: instances\[0\]\.grasps\[0\]\.angle_rad must be a finite number"):
        read_meta(tmp_path / "meta.json")


def test_bad_catalog_yaml_is_one_config_error(tmp_path):
    from sim_datagen.catalog import load_catalog

    for name, text in [("tab", "drugs:\n\t- {short: A}\n"), ("tag", "drugs: !!python/object/apply:os.system ['true']\n"),
                       ("nan", "drugs:\n- {short: A, name: A, shape: cylinder, size_mm: [.nan, 50], mass_kg: 0.1}\n"),
                       ("type", "drugs:\n- {short: A, name: A, shape: cylinder, size_mm: 35, mass_kg: 0.1}\n")]:  # fmt: skip
        (tmp_path / f"{name}.yaml").write_text(text)
        with pytest.raises(ConfigError, match=rf"{name}\.yaml"):
            load_catalog(tmp_path / f"{name}.yaml")


# --- resumed runs keep their logs ------------------------------------------------------------------------
def test_resumed_csv_logger_appends_and_rerun_file_is_not_overwritten(tmp_path):
    from training.loggers import ResumableCSVLogger, free_path

    first = ResumableCSVLogger(save_dir=str(tmp_path), name="", version="")
    first.log_metrics({"train/loss": 1.0}, step=0)
    first.save()
    second = ResumableCSVLogger(save_dir=str(tmp_path), name="", version="")
    second.log_metrics({"train/loss": 0.5, "val/map": 0.1}, step=5)
    second.save()
    rows = (tmp_path / "metrics.csv").read_text().splitlines()
    assert rows[0].split(",") == ["step", "train/loss", "val/map"] and len(rows) == 3
    assert rows[1].startswith("0,1.0") and rows[2].startswith("5,0.5")
    (tmp_path / "run.rrd").write_bytes(b"x")
    assert free_path(tmp_path / "run.rrd") == tmp_path / "run.1.rrd"
    assert free_path(tmp_path / "new.rrd") == tmp_path / "new.rrd"


def test_early_stopping_checks_after_validation_so_a_resume_can_end_its_epoch():
    from hydra import compose, initialize_config_dir

    conf = str(Path(__file__).resolve().parents[1] / "conf")
    with initialize_config_dir(config_dir=conf, version_base="1.3"):
        cfg = compose(config_name="train", overrides=["model=yolo_easb"])
    assert cfg.callbacks.early_stopping.check_on_train_epoch_end is False
    assert cfg.logger.csv._target_ == "training.loggers.ResumableCSVLogger"


# --- a fast subset of the suite -----------------------------------------------------------------------------
def test_suite_subset_labelme_corpus_and_fuzzer(tmp_path):
    from evaluation.reliability import fuzz, readers

    row = readers.labelme(tmp_path / "lm")
    assert row.cases >= 30 and row.crashes == 0 and row.lost_or_modified == 0, row.failures
    fz = fuzz.run_fuzz(60)
    assert fz.cases == 60 and fz.crashes == 0 and fz.lost_or_modified == 0, fz.failures


def test_suite_subset_planner_problems():
    from evaluation.reliability import planner_fuzz

    row = planner_fuzz.run(12, seed=1, dense=501, progress=False)
    assert row.cases == 12 and row.crashes == 0, row.failures
    assert row.accepted + row.clear_errors == 12


def test_planner_problems_do_not_depend_on_the_process_split():
    from evaluation.reliability import planner_fuzz

    one = planner_fuzz.run(8, seed=2, dense=201, progress=False, workers=1)
    two = planner_fuzz.run(8, seed=2, dense=201, progress=False, workers=2)
    assert (one.cases, one.accepted, one.clear_errors, one.crashes) == (two.cases, two.accepted, two.clear_errors, two.crashes)
    assert one.notes[1:] == two.notes[1:]  # the same problems per kind and the same PlanningError reasons


def test_suite_classifies_outcomes():
    from evaluation.reliability.common import Row, classify, tally

    row = Row("t")
    tally(row, "a", classify(lambda: (_ for _ in ()).throw(RecursionError("deep")), ["f.json"]), "reject")
    tally(row, "b", classify(lambda: (_ for _ in ()).throw(DataError("f.json: bad")), ["f.json"]), "reject")
    tally(row, "c", classify(lambda: (_ for _ in ()).throw(DataError("bad")), ["f.json"]), "reject")
    tally(row, "d", classify(lambda: warnings.warn("f.json: clipped", stacklevel=1), ["f.json"]), "reject")
    tally(row, "e", classify(lambda: None, ["f.json"]), "reject")
    tally(row, "f", classify(lambda: None, ["f.json"]), "accept")
    assert (row.cases, row.clear_errors, row.warnings, row.accepted, row.crashes) == (6, 1, 1, 1, 3)
