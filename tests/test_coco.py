"""COCO export: pycocotools loads it, masks survive, COCOeval scores ground truth as perfect predictions."""

import contextlib
import io
import json
import warnings
from pathlib import Path

import numpy as np
import pytest
from pycocotools.cocoeval import COCOeval

from datasets.coco import load_coco, predictions_to_coco, to_coco, write_coco
from datasets.errors import DataError
from datasets.labelme import DEFAULT_CLASS_NAMES, LabelmeWarning, load_labelme

FIXTURES = Path(__file__).parent / "fixtures" / "labelme"


@pytest.fixture(scope="module")
def samples():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", LabelmeWarning)
        return [load_labelme(FIXTURES / f"{n}.json", load_image=False) for n in ("mixed", "embedded")]


def segm_stats(gt: dict, results: list[dict]) -> np.ndarray:
    with contextlib.redirect_stdout(io.StringIO()):
        coco_gt = load_coco(gt)
        ev = COCOeval(coco_gt, coco_gt.loadRes(results), iouType="segm")
        ev.evaluate()
        ev.accumulate()
        ev.summarize()
    return ev.stats


def test_written_file_loads_in_pycocotools_with_the_same_masks(samples, tmp_path):
    path = write_coco(samples, tmp_path / "gt.json", DEFAULT_CLASS_NAMES, image_ids=[10, 20])
    coco = load_coco(path)
    assert sorted(coco.getImgIds()) == [10, 20]
    assert [c["name"] for c in coco.loadCats(coco.getCatIds())] == list(DEFAULT_CLASS_NAMES)
    for sample, image_id in zip(samples, (10, 20)):
        anns = coco.loadAnns(coco.getAnnIds(imgIds=[image_id]))
        assert len(anns) == len(sample)
        for k, ann in enumerate(anns):
            assert np.array_equal(coco.annToMask(ann).astype(bool), sample.masks[k])
            assert coco.loadCats(ann["category_id"])[0]["name"] == sample.labels[k]
            assert ann["area"] == sample.masks[k].sum() and ann["iscrowd"] == 0
            x1, y1, x2, y2 = sample.boxes[k]
            assert ann["bbox"] == [x1, y1, x2 - x1, y2 - y1]
    assert not list(tmp_path.glob(".*.tmp"))


def test_ground_truth_as_predictions_scores_ap_1_and_a_wrong_class_does_not(samples):
    gt = to_coco(samples, DEFAULT_CLASS_NAMES)
    perfect = []
    for image_id, s in enumerate(samples, start=1):
        perfect += predictions_to_coco(image_id, s.masks, np.linspace(0.9, 0.5, len(s)), s.class_ids)
    assert segm_stats(gt, perfect)[0] == pytest.approx(1.0)
    wrong = [dict(r) for r in perfect]
    for r in wrong[:4]:
        r["category_id"] = r["category_id"] % len(DEFAULT_CLASS_NAMES) + 1
    assert segm_stats(gt, wrong)[0] < 0.9


def test_prediction_probabilities_are_thresholded_and_empty_is_empty():
    probs = np.zeros((1, 8, 8), np.float32)
    probs[0, 2:5, 3:7] = 0.8
    (r,) = predictions_to_coco(3, probs, [0.7], [2])
    assert r["category_id"] == 3 and r["bbox"] == [3.0, 2.0, 4.0, 3.0] and r["score"] == pytest.approx(0.7)
    json.dumps(r)
    assert predictions_to_coco(3, np.zeros((0, 8, 8), bool), [], []) == []
    with pytest.raises(ValueError, match="lengths differ"):
        predictions_to_coco(3, probs, [0.7, 0.1], [2])


def test_class_names_that_disagree_with_the_class_map_are_refused_and_nothing_is_written(samples, tmp_path):
    path = write_coco(samples, tmp_path / "gt.json", DEFAULT_CLASS_NAMES)
    before = path.read_bytes()
    with pytest.raises(DataError, match=r"label 'Amo' has class id 1, but class_names\[1\] is 'Yun'"):
        write_coco(samples, path, ["Amo", "Yun", *DEFAULT_CLASS_NAMES[2:]])
    assert path.read_bytes() == before and not list(tmp_path.glob(".*.tmp"))
