"""Physical grasp trials: a generated scene rebuilt from meta.json, a known-good grasp on an isolated box
succeeds, a grasp beside it closes on nothing, a too-narrow opening stays above the box (depth-aware jaw
placement) or, at a fixed insertion, lands a finger on it."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from hydra import compose, initialize_config_dir

from inference.grasp_pose import Grasp2D
from inference.sim.grasp_trial import TrialParams, first_positive, rebuild_scene, run_trial, run_trials

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def isolated_box(tmp_path_factory):
    """One Amoxicillin box (95 x 50 x 20 mm) lying flat in the tray, written as a data set scene."""
    from sim_datagen.generate import SceneGenerator
    from sim_datagen.writer import write_scene

    out = tmp_path_factory.mktemp("trial")
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        cfg = compose(config_name="datagen", overrides=[f"out={out}", "progress=false", "preview=0"])
    gen = SceneGenerator(cfg)
    try:
        c, s = np.cos(0.3), np.sin(0.3)  # yawed 0.6 rad
        scene = gen.generate(0, drops=[(1, (0.03, -0.02, 0.0102), (c, 0.0, 0.0, s))])
    finally:
        gen.close()
    return write_scene(scene, out)


def _meta(scene_dir):
    return json.loads((Path(scene_dir) / "meta.json").read_text())


def test_rebuilt_scene_stays_where_meta_says(isolated_box):
    model, data, info = rebuild_scene(isolated_box)
    pos = np.asarray(_meta(isolated_box)["instances"][0]["pose"]["position_m"])
    np.testing.assert_allclose(data.xpos[info.body_of[1]], pos, atol=1e-3)
    assert max(info.drift_m.values()) < 1e-3


def test_known_good_grasp_on_an_isolated_box_succeeds(isolated_box):
    inst = _meta(isolated_box)["instances"][0]
    gi = first_positive(inst)
    assert gi is not None
    r = run_trial(isolated_box, 1, Grasp2D.from_meta(inst["grasps"][gi]))
    assert r.success, r.reason
    assert r.lift_m == pytest.approx(0.10, abs=0.005)
    assert r.slip_m < 0.002
    assert r.opening_m == pytest.approx(0.05, abs=2e-3)  # closed on the 50 mm side
    assert r.sim_s > 1.0 + 0.10 / 0.1  # hold 1 s + lift 10 cm at 0.1 m/s


def test_grasp_beside_the_object_is_an_empty_grasp(isolated_box):
    g = Grasp2D.from_meta(_meta(isolated_box)["instances"][0]["grasps"][0])
    beside = replace(
        g, center_px=(g.center_px[0] + 90.0, g.center_px[1] - 60.0)
    )  # ~ 0.1 m away, on the floor
    r = run_trial(isolated_box, 1, beside, params=TrialParams(use_mask=False))
    assert not r.success
    assert r.reason == "empty grasp"


def test_too_narrow_opening_never_drives_a_finger_into_the_box(isolated_box):
    g = Grasp2D.from_meta(_meta(isolated_box)["instances"][0]["grasps"][0])
    narrow = replace(g, width_px=g.width_px * 0.5)  # opening ~ 35 mm for a 50 mm box
    r = run_trial(isolated_box, 1, narrow, params=TrialParams(use_mask=False))
    assert (r.success, r.reason) == (False, "empty grasp")  # the depth under the fingers is the box top
    assert r.grasp3d.insertion_m < 0  # tips stay above it
    r = run_trial(isolated_box, 1, narrow, params=TrialParams(use_mask=False, fixed_insertion_m=0.015))
    assert not r.success
    assert r.reason.startswith("collision on approach: drug_1 (Amo) with the pad")


def test_run_trials_reports_a_bad_scene_and_runs_the_rest(isolated_box, tmp_path):
    g = Grasp2D.from_meta(_meta(isolated_box)["instances"][0]["grasps"][0])
    results = run_trials([(tmp_path / "missing", 1, g), (isolated_box, 1, g)], progress=False)
    assert not results[0].success and results[0].reason.startswith("bad scene:")
    assert "meta.json" in results[0].reason
    assert results[1].success


def test_trial_margin_is_the_cells():
    """A trial opens the jaws as the UR5 cell does (width + the cell's margin), so it tests the grasp the cell
    would execute."""
    import yaml

    cell = yaml.safe_load((ROOT / "conf" / "pipeline" / "paper.yaml").read_text())
    assert TrialParams().margin_m == cell["grasp"]["margin_m"]


def test_a_study_row_trialled_under_other_settings_is_stale():
    from evaluation.reports.grasp import trial_params
    from evaluation.reports.grasp_study import stale_trials

    now = {"physical": {"positive": {"n": 100}, "trial_params": trial_params()}}
    assert not stale_trials(now)
    assert stale_trials({"physical": {"positive": {"n": 100}}})  # scored before the settings were recorded
    assert stale_trials({"physical": {"positive": {"n": 100}, "trial_params": {**trial_params(), "margin_m": 0.01}}})
    assert not stale_trials({"rect_acc": 0.9})  # no trials: nothing to redo
