"""Table 4 (evaluation.reports.framework): the pick verdict on hand-made scenes, and a row over a fake pipeline."""

import json

import numpy as np
import pytest

from evaluation.reports.framework import judge_pick, run_row, summarise_row
from evaluation.reports.grasp import iter_scenes
from inference.grasp_pose import Grasp2D
from inference.pipeline import NothingFound
from inference.selection import Instance
from tests.grasp_scenes import make_grasp_scenes


@pytest.fixture(scope="module")
def scenes(tmp_path_factory):
    root = make_grasp_scenes(tmp_path_factory.mktemp("t4") / "set", n=3)
    return root, {st.scene_dir.name: st for st in iter_scenes(root, "train", ids=["scene_000000", "scene_000001"])}


def positive_grasp(st, k=0) -> Grasp2D:
    meta = json.loads((st.scene_dir / "meta.json").read_text())
    g = meta["instances"][k]["grasps"][1]
    return Grasp2D(tuple(g["center_px"]), g["angle_rad"], g["width_px"], 1.0, g["jaw_size_px"])


def test_judge_pick_outcomes(scenes):
    _, by_id = scenes
    st = by_id["scene_000000"]  # drug 1 has positives, drug 2 has none
    t1, t2 = st.targets
    good = positive_grasp(st)
    turned = Grasp2D(good.center_px, good.angle_rad + np.pi / 2, good.width_px, 1.0, good.jaw_size_px)
    assert judge_pick(st.targets, t1.mask, good)["outcome"] == "correct"
    assert judge_pick(st.targets, t1.mask, turned)["outcome"] == "rect_miss"  # 90 deg off: the angle test fails
    assert judge_pick(st.targets, t2.mask, good)["outcome"] == "no_positive"  # selected the drug without a positive
    nowhere = np.zeros_like(t1.mask)
    nowhere[:5, :5] = True
    assert judge_pick(st.targets, nowhere, good)["outcome"] == "wrong_target"  # the mask is no drug
    half = t1.mask & (np.cumsum(t1.mask, axis=1) <= 3)  # a sliver of drug 1: IoU far below 0.5
    assert judge_pick(st.targets, half, good)["outcome"] == "wrong_target"
    assert judge_pick(st.targets, t1.mask, None)["outcome"] == "no_grasp"
    # segmentation off: the drug under the grasp centre is the target
    assert judge_pick(st.targets, None, good)["outcome"] == "correct"
    off = Grasp2D((2.0, 2.0), good.angle_rad, good.width_px, 1.0, good.jaw_size_px)
    assert judge_pick(st.targets, None, off)["outcome"] == "off_drug"


class FakePipeline:
    """perceive / choose_target like inference.pipeline.Pipeline: picks drug 1 with its positive grasp in
    scene 0, and finds nothing in scene 1."""

    def __init__(self, by_id):
        self.by_id, self.camera = by_id, None

    def perceive(self):
        from types import SimpleNamespace

        frame = self.camera.capture()
        st = next(s for s in self.by_id.values() if s.rgb.shape == frame.rgb.shape and np.array_equal(s.rgb, frame.rgb))
        if st.scene_dir.name == "scene_000001":
            raise NothingFound("no drug")
        # ranked: drug 2 first (its top-1 has no positive), drug 1 second (the one the 3-D checks let through)
        instances = [Instance(t.mask, "Ban") for t in st.targets]
        return SimpleNamespace(st=st, instances=instances, ranking=[1, 0],
                               timings_ms={"capture": 5.0, "segmentation": 2.0, "selection": 1.0})  # fmt: skip

    def choose_target(self, p):
        from types import SimpleNamespace

        return SimpleNamespace(instance=p.instances[0], grasp2d=positive_grasp(p.st)), {"grasp": 3.0, "pose": 0.5}

    def _grasps_on(self, p, inst):
        return [positive_grasp(p.st)]


def _row_args(root, tmp_path):
    """run_row's report config, the two scenes of the fixture and a cache file."""
    from omegaconf import OmegaConf

    rc = OmegaConf.create({"data_root": str(root), "split": "train", "match_iou": 0.5})
    return rc, ["scene_000000", "scene_000001"], tmp_path / "row.jsonl"


def test_row_counts_every_scene_and_resumes(scenes, tmp_path):
    root, by_id = scenes
    rc, ids, cache = _row_args(root, tmp_path)
    recs = run_row(FakePipeline(by_id), ids, rc, cache, "row")
    assert [r["outcome"] for r in recs] == ["correct", "no_grasp"]
    assert [r["top1_outcome"] for r in recs] == ["no_positive", "no_grasp"]  # top-ranked drug 2 has no positive
    assert recs[0]["timings_ms"] == {"segmentation": 2.0, "selection": 1.0, "grasp": 3.0, "pose": 0.5}
    assert "no drug" in recs[1]["reason"]
    s = summarise_row(recs)
    assert s["acc"] == 0.5 and s["acc_top1"] == 0.0 and s["n"] == 2 and s["stages"]["grasp"]["median_ms"] == 3.0
    again = run_row(None, ids, rc, cache, "row")  # every scene cached: nothing is run again
    assert [r["outcome"] for r in again] == ["correct", "no_grasp"]


def test_row_redoes_scenes_judged_against_other_grasp_labels(scenes, tmp_path):
    """A cached verdict made before the set was relabelled (meta.json grasp_labels changed) is not resumed."""
    import json

    root, by_id = scenes
    rc, ids, cache = _row_args(root, tmp_path)
    first = run_row(FakePipeline(by_id), ids, rc, cache, "row")
    stale = [dict(r, outcome="rect_miss", correct=False, grasp_labels=99) for r in first]
    cache.write_text("".join(json.dumps(r) + "\n" for r in stale))
    again = run_row(FakePipeline(by_id), ids, rc, cache, "row")  # the cached lines name labels v99: redone
    assert [r["outcome"] for r in again] == ["correct", "no_grasp"]
    assert all(r["grasp_labels"] == json.loads((root / r["scene"] / "meta.json").read_text()).get("grasp_labels", 1)
               for r in again)  # fmt: skip


def test_row_redoes_scenes_judged_with_other_models(scenes, tmp_path):
    """A cached verdict of another model card (retrained, swapped, or not recorded) is not resumed; the same card's
    is."""
    import json

    root, by_id = scenes
    rc, ids, cache = _row_args(root, tmp_path)
    first = run_row(FakePipeline(by_id), ids, rc, cache, "row", models={"grasp": "iaffga.json:aaaa"})
    assert all(r["models"] == {"grasp": "iaffga.json:aaaa"} for r in first)
    same = run_row(None, ids, rc, cache, "row", models={"grasp": "iaffga.json:aaaa"})  # cached: nothing re-run
    assert [r["outcome"] for r in same] == ["correct", "no_grasp"]
    stale = [dict(r, outcome="rect_miss", correct=False) for r in first]
    cache.write_text("".join(json.dumps(r) + "\n" for r in stale))
    again = run_row(FakePipeline(by_id), ids, rc, cache, "row", models={"grasp": "iaffga_scene.json:bbbb"})
    assert [r["outcome"] for r in again] == ["correct", "no_grasp"]
    assert all(r["models"] == {"grasp": "iaffga_scene.json:bbbb"} for r in again)


def test_card_signature_changes_with_the_card_and_extra_cards_fall_back_to_the_shipped_folder(tmp_path):
    from evaluation.reports import framework
    from inference.model_dir import SHIPPED_DIR

    card = tmp_path / "iaffga.json"
    card.write_text('{"input": {"form": "scene"}}')
    sig = framework.card_signature({"grasp": card})
    assert sig["grasp"].startswith("iaffga.json:") and framework.card_form(card) == "scene"
    card.write_text('{"input": {"form": "crop"}}')
    assert framework.card_signature({"grasp": card}) != sig and framework.card_form(card) == "crop"
    assert framework._card_path(tmp_path, "iaffga.json") == card  # in the folder: that one
    assert framework._card_path(tmp_path, "nowhere.json") == tmp_path / "nowhere.json"  # the missing-card error names it
    shipped = SHIPPED_DIR / "srcnn.json"
    assert framework._card_path(tmp_path, shipped.name) == shipped  # absent from the folder: the shipped one


def test_pipeline_signature_follows_the_pipeline_settings_but_not_its_model_names(monkeypatch):
    from omegaconf import OmegaConf

    from evaluation.reports import framework

    settings = {"grasp": {"wall_turn": False}, "models": {"grasp": "iaffga.json"}}
    monkeypatch.setattr(framework, "compose", lambda *a, **k: OmegaConf.create({"pipeline": settings}))
    before = framework.pipeline_signature("paper")
    assert before.startswith("paper:") and framework.pipeline_signature("paper") == before
    settings["models"]["grasp"] = "other.json"  # the card signature covers the models
    assert framework.pipeline_signature("paper") == before
    settings["grasp"]["wall_turn"] = True  # a changed default: the cached lines are redone
    assert framework.pipeline_signature("paper") != before
