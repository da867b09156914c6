"""LabelMe reader: equality with labelme's own shapes_to_label, round trip, and every bad-input case."""

import hashlib
import json
import shutil
import warnings
from pathlib import Path

import numpy as np
import PIL.Image
import pytest
from labelme._label_file import LabelFile
from labelme.utils import shapes_to_label

from datasets.errors import ConfigError, DataError
from datasets.labelme import (
    DEFAULT_CLASS_NAMES,
    LabelmeWarning,
    load_labelme,
    load_labelme_folder,
    make_class_map,
    masks_to_labelme_shapes,
    write_labelme,
)

FIXTURES = Path(__file__).parent / "fixtures" / "labelme"
AREA = ("polygon", "rectangle", "circle", "mask", "oriented_rectangle")


def labelme_masks(json_path: Path, names=DEFAULT_CLASS_NAMES) -> tuple[np.ndarray, np.ndarray]:
    """labelme's own reading: LabelFile + shapes_to_label over its area shapes -> (cls, ins) maps."""
    lf = LabelFile(str(json_path))
    shapes = [s for s in lf.shapes if s["shape_type"] in AREA]
    raw = json.loads(json_path.read_text())
    return shapes_to_label(
        (raw["imageHeight"], raw["imageWidth"]), shapes, {n: i + 1 for i, n in enumerate(names)}
    )


def assert_equals_labelme(sample, json_path: Path, names=DEFAULT_CLASS_NAMES) -> None:
    cls, ins = labelme_masks(json_path, names)
    assert len(sample) == ins.max()
    for k in range(len(sample)):
        assert np.array_equal(sample.masks[k], ins == k + 1), f"instance {k} differs from labelme"
        assert (cls[sample.masks[k]] == sample.class_ids[k] + 1).all()


def write_case(
    tmp_path: Path, shapes: list, h: int = 32, w: int = 48, name: str = "case", **overrides
) -> Path:
    """A LabelMe JSON + PNG image in tmp_path (the JSON's top-level keys can be overridden)."""
    PIL.Image.fromarray(np.full((h, w, 3), 128, np.uint8)).save(tmp_path / f"{name}.png")
    raw = {"version": "6.3.1", "flags": {}, "shapes": shapes, "imagePath": f"{name}.png", "imageData": None}
    raw |= {"imageHeight": h, "imageWidth": w} | overrides
    path = tmp_path / f"{name}.json"
    path.write_text(json.dumps(raw))
    return path


def poly(label, points, shape_type="polygon", group_id=None, **extra):
    return {
        "label": label,
        "points": points,
        "group_id": group_id,
        "shape_type": shape_type,
        "flags": {},
    } | extra


# --- labelme compatibility ----------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["mixed", "embedded"])
def test_fixture_masks_equal_labelme_shapes_to_label(name):
    path = FIXTURES / f"{name}.json"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", LabelmeWarning)
        sample = load_labelme(path)
    assert_equals_labelme(sample, path)
    assert sample.image.shape == (sample.height, sample.width, 3) and sample.image.dtype == np.uint8
    assert sample.masks.dtype == bool and sample.class_ids.dtype == np.int64
    assert sample.boxes.shape == (len(sample), 4) and sample.boxes.dtype == np.float32


def test_mixed_fixture_covers_every_shape_type_and_grouping():
    types = {s["shape_type"] for s in LabelFile(str(FIXTURES / "mixed.json")).shapes}
    assert set(AREA) | {"point", "line"} <= types
    with pytest.warns(LabelmeWarning) as caught:
        sample = load_labelme(FIXTURES / "mixed.json")
    assert [str(w.message).split(": ", 1)[1] for w in caught] == [
        "shape 10 (label 'Ory', point): skipped, a point has no area",
        "shape 11 (label 'Ory', line): skipped, a line has no area",
    ]
    # 12 shapes: 2 ignored, 2 merged into one 'Lia' instance, two null-group 'VE' kept apart
    assert sample.labels == ["Amo", "Yun", "Niu", "Ban", "Lia", "VE", "VE", "Cel", "Hyd"]
    assert sample.group_ids[4] == 1 and sample.group_ids[5] is None
    assert sample.class_ids.tolist() == [DEFAULT_CLASS_NAMES.index(n) for n in sample.labels]
    lia = sample.masks[4]
    assert lia[50, 10] and lia[50, 35] and not lia[50, 25]  # both parts, nothing between
    # the later 'Cel' polygon owns the pixels it shares with the first 'Amo' polygon
    assert sample.masks[7][20, 25] and not sample.masks[0][20, 25]
    assert not (sample.masks.sum(axis=0) > 1).any()


def test_boxes_are_tight_with_exclusive_max():
    sample = load_labelme(FIXTURES / "embedded.json")
    for mask, (x1, y1, x2, y2) in zip(sample.masks, sample.boxes):
        ys, xs = np.nonzero(mask)
        assert (x1, y1, x2, y2) == (xs.min(), ys.min(), xs.max() + 1, ys.max() + 1)


def test_embedded_image_data_is_used_when_image_path_is_missing():
    sample = load_labelme(FIXTURES / "embedded.json")
    assert sample.image_path is None
    expected = np.random.default_rng(1).integers(
        0, 256, (64, 96, 3), dtype=np.uint8
    )  # make_fixtures.image(1)
    assert np.array_equal(sample.image, expected)


def test_round_trip_masks_to_labelme_and_back(tmp_path):
    h, w = 60, 80
    yy, xx = np.mgrid[:h, :w]
    masks = np.zeros((5, h, w), bool)
    masks[0] = (yy - 15) ** 2 / 100 + (xx - 20) ** 2 / 200 <= 1  # ellipse
    masks[1, 35:55, 5:25] = True  # rectangle with a hole: needs a mask shape
    masks[1, 42:46, 12:16] = False
    masks[2, 5:20, 45:50] = True  # two parts of one instance
    masks[2, 25:30, 45:70] = True
    masks[3, 40, 40:70] = True  # a one-pixel line and a lone pixel
    masks[3, 50, 75] = True
    masks[4] = ((xx - 60) + (yy - 50) > -8) & ((xx - 60) - (yy - 50) < 8) & (yy < 58) & (xx > 50) & ~masks[3]
    labels = ["Amo", "Yun", "Lia", "VE", "Cel"]
    PIL.Image.fromarray(np.zeros((h, w, 3), np.uint8)).save(tmp_path / "rt.png")
    shapes = masks_to_labelme_shapes(masks, labels)
    assert {s["shape_type"] for s in shapes} == {"polygon", "mask"}
    path = write_labelme(tmp_path / "rt.json", shapes, tmp_path / "rt.png", h, w)

    LabelFile(str(path))  # labelme's own reader accepts what we write
    sample = load_labelme(path)
    assert sample.labels == labels and sample.group_ids == [0, 1, 2, 3, 4]
    assert np.array_equal(sample.masks, masks)
    assert_equals_labelme(sample, path)


def test_polygons_only_round_trip_is_exact_for_simple_shapes(tmp_path):
    h, w = 40, 50
    yy, xx = np.mgrid[:h, :w]
    masks = np.stack([(yy - 20) ** 2 + (xx - 15) ** 2 <= 81, (abs(yy - 20) + abs(xx - 38) <= 9)])
    shapes = masks_to_labelme_shapes(masks, ["Yun", "Ory"], exact=False)
    assert [s["shape_type"] for s in shapes] == ["polygon", "polygon"]
    PIL.Image.fromarray(np.zeros((h, w, 3), np.uint8)).save(tmp_path / "p.png")
    sample = load_labelme(write_labelme(tmp_path / "p.json", shapes, tmp_path / "p.png", h, w))
    assert np.array_equal(sample.masks, masks)


def test_class_map_forms():
    names = ["Amo", "Yun"]
    assert make_class_map(names) == {"Amo": 0, "Yun": 1}
    sample = load_labelme(FIXTURES / "embedded.json", class_map=["Amo", "Yin"])
    assert sample.class_ids.tolist() == [1, 0]
    sample = load_labelme(FIXTURES / "embedded.json", class_map={"Amo": 5, "Yin": 2})
    assert sample.class_ids.tolist() == [2, 5]
    for bad in ("Amo", ["Amo", "Amo"], ["Amo", ""], {"Amo": -1}, {"Amo": True}):
        with pytest.raises(ConfigError):
            load_labelme(FIXTURES / "embedded.json", class_map=bad)


@pytest.mark.filterwarnings("ignore::datasets.labelme.LabelmeWarning")
def test_without_image_the_size_is_still_checked(tmp_path):
    sample = load_labelme(FIXTURES / "mixed.json", load_image=False)
    assert sample.image is None and (sample.height, sample.width) == (64, 96)
    path = write_case(tmp_path, [poly("Amo", [[1, 1], [9, 1], [9, 9]])], imageWidth=50)
    with pytest.raises(DataError, match="imageWidth is 50 but the image is 48x32"):
        load_labelme(path, load_image=False)


# --- bad input ------------------------------------------------------------------------------------------------


def test_malformed_json_names_the_file(tmp_path):
    path = tmp_path / "broken.json"
    path.write_text('{"shapes": [ {"label": "Amo", ')
    with pytest.raises(DataError, match=r"broken\.json: malformed JSON \(line 1"):
        load_labelme(path)
    path.write_text("[1, 2]")
    with pytest.raises(DataError, match="not a LabelMe file"):
        load_labelme(path)


def test_missing_image(tmp_path):
    path = write_case(tmp_path, [], imagePath="elsewhere/photo.png")
    with pytest.raises(DataError, match=r"case\.json: image .*photo\.png .* is missing; put the image"):
        load_labelme(path)


def test_unreadable_image(tmp_path):
    path = write_case(tmp_path, [])
    (tmp_path / "case.png").write_bytes(b"\x89PNG\r\n\x1a\n not really a png")
    for load_image in (True, False):
        with pytest.raises(DataError, match=r"case\.png .* is unreadable"):
            load_labelme(path, load_image=load_image)
    path = write_case(tmp_path, [], imageData="bm90IGFuIGltYWdl")
    with pytest.raises(DataError, match="embedded imageData is unreadable"):
        load_labelme(path)


def test_image_size_disagreeing_with_json(tmp_path):
    path = write_case(tmp_path, [], imageHeight=480, imageWidth=640)
    with pytest.raises(DataError, match=r"case\.json: imageHeight is 480 but the image is 48x32"):
        load_labelme(path)


def test_unknown_label_says_which_labels_are_known(tmp_path):
    shapes = [poly("Amo", [[1, 1], [9, 1], [9, 9]]), poly("Aspirin", [[10, 10], [20, 10], [20, 20]])]
    path = write_case(tmp_path, shapes)
    with pytest.raises(DataError) as err:
        load_labelme(path)
    msg = str(err.value)
    assert "case.json: shape 1 (label 'Aspirin', polygon)" in msg
    assert "Known labels: Yun, Amo, Yin" in msg and "add it to the class names" in msg


@pytest.mark.parametrize(
    "shape, expected",
    [
        (
            poly("Amo", [[1, 1], [9, 9]]),
            r"shape 0 \(label 'Amo', polygon\): degenerate polygon with 2 points",
        ),
        (
            poly("Amo", [[1, 1], [5, 5], [9, 9]]),
            r"shape 0 \(label 'Amo', polygon\): degenerate polygon of zero area",
        ),
        (poly("Yun", [[3, 3], [3, 20]], "rectangle"), "degenerate rectangle of zero area"),
        (poly("Niu", [[5, 5], [5, 5]], "circle"), "degenerate circle of zero area"),
    ],
)
def test_degenerate_shape_warns_and_is_skipped_or_raises_when_strict(tmp_path, shape, expected):
    keep = poly("Ban", [[20, 20], [30, 20], [30, 30]])
    path = write_case(tmp_path, [shape, keep])
    with pytest.warns(LabelmeWarning, match=expected):
        sample = load_labelme(path)
    assert sample.labels == ["Ban"]
    with pytest.raises(DataError, match=expected + ".*strict mode"):
        load_labelme(path, strict=True)


def test_out_of_image_polygon_is_clipped_like_labelme(tmp_path):
    shapes = [
        poly("Amo", [[-10, 5], [30, -6], [60, 40], [10, 25]]),
        poly("Cel", [[60, 60], [70, 60], [70, 70]]),
    ]
    path = write_case(tmp_path, shapes)
    with pytest.warns(LabelmeWarning) as caught:
        sample = load_labelme(path)
    messages = [str(w.message) for w in caught]
    assert any("shape 0 (label 'Amo', polygon): reaches outside the 48x32 image" in m for m in messages)
    assert any("shape 1 (label 'Cel', polygon): lies entirely outside the 48x32 image" in m for m in messages)
    assert len(messages) == 2
    assert sample.labels == ["Amo"] and sample.masks[0].any()
    cls, ins = shapes_to_label((32, 48), LabelFile(str(path)).shapes[:1], {"Amo": 1})
    assert np.array_equal(sample.masks[0], ins == 1)
    with pytest.raises(DataError, match="reaches outside.*strict mode"):
        load_labelme(path, strict=True)


def test_circle_reaching_outside_is_reported_though_its_points_are_inside(tmp_path):
    path = write_case(tmp_path, [poly("Niu", [[5, 5], [15, 5]], "circle")])
    with pytest.warns(LabelmeWarning, match=r"reaches outside the 48x32 image \(x -5.0..15.0"):
        sample = load_labelme(path)
    assert_equals_labelme(sample, path)


def test_mask_shape_problems(tmp_path):
    from datasets._masks import encode_mask_png

    crop = encode_mask_png(np.ones((5, 4), bool))
    path = write_case(tmp_path, [poly("Ban", [[2, 2], [6, 9]], "mask", mask=crop)])  # box is 5x8, PNG 4x5
    with pytest.raises(DataError, match=r"shape 0 \(label 'Ban', mask\): the mask PNG is 4x5 \(WxH\)"):
        load_labelme(path)
    path = write_case(tmp_path, [poly("Ban", [[46, 30], [49, 34]], "mask", mask=crop)])
    with pytest.warns(LabelmeWarning, match="reaches outside the 48x32 image; clipped"):
        sample = load_labelme(path)
    assert sample.masks[0].sum() == 2 * 2
    path = write_case(tmp_path, [poly("Ban", [[2, 2], [6, 9]], "mask", mask="%%%")])
    with pytest.raises(DataError, match="not a readable base64 PNG"):
        load_labelme(path)


def test_malformed_shapes(tmp_path):
    cases = [
        (poly("Amo", [[1, 1], [2]]), "'points' must be a non-empty list"),
        (poly("Amo", [[1, 1], [5, 5], [9, 1]], "blob"), "unknown shape_type; supported"),
        (poly("Amo", [[1, 1], [5, 5], [9, 1]], group_id="a"), "group_id must be an integer"),
        (poly("Amo", [[1, 1], [5, 5], [9, 1]], "rectangle"), "a rectangle needs exactly 2 points, got 3"),
        (poly("", [[1, 1], [5, 5], [9, 1]]), "shape 0 has no label"),
    ]
    for shape, expected in cases:
        with pytest.raises(DataError, match=expected):
            load_labelme(write_case(tmp_path, [shape]))


def test_instance_covered_by_later_shapes_is_reported(tmp_path):
    shapes = [poly("Amo", [[5, 5], [10, 5], [10, 10]]), poly("Cel", [[0, 0], [40, 0], [40, 30], [0, 30]])]
    path = write_case(tmp_path, shapes)
    with pytest.warns(
        LabelmeWarning, match=r"instance \(label 'Amo', group_id None\) of shapes \[0\] is entirely"
    ):
        assert load_labelme(path).labels == ["Cel"]


# --- folders --------------------------------------------------------------------------------------------------


def _tree_digest(root: Path) -> dict[str, str]:
    return {
        str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in root.rglob("*")
        if p.is_file()
    }


def test_folder_loads_good_files_and_reports_all_bad_ones(tmp_path):
    for name in ("mixed.json", "mixed.png", "embedded.json"):
        shutil.copy(FIXTURES / name, tmp_path / name)
    (tmp_path / "broken.json").write_text("{not json")
    write_case(tmp_path, [poly("Aspirin", [[1, 1], [9, 1], [9, 9]])], name="unknown")
    write_case(tmp_path, [], name="noimage", imagePath="gone.png")
    write_case(tmp_path, [poly("Amo", [[1, 1], [9, 9]])], name="degenerate")
    before = _tree_digest(tmp_path)

    with pytest.warns(LabelmeWarning, match="were clipped or skipped; see LoadReport.warnings"):
        report = load_labelme_folder(tmp_path)
    assert sorted(s.json_path.name for s in report.samples) == [
        "degenerate.json",
        "embedded.json",
        "mixed.json",
    ]
    assert sorted(p.name for p, _ in report.bad) == ["broken.json", "noimage.json", "unknown.json"]
    assert all(s.image is None for s in report.samples)
    summary = report.summary()
    assert summary.startswith(f"{tmp_path}: 3 of 6 LabelMe files could not be loaded (the other 3 loaded")
    assert "broken.json: malformed JSON" in summary and "'Aspirin' is not in the class map" in summary
    assert "gone.png" in summary
    assert {p.name for p, _ in report.warnings} == {"mixed.json", "degenerate.json"}
    assert _tree_digest(tmp_path) == before  # nothing lost or modified

    with pytest.raises(DataError) as err, pytest.warns(LabelmeWarning, match="2 shapes in 1 files"):
        load_labelme_folder(tmp_path, strict=True)
    assert "4 of 6 LabelMe files could not be loaded" in str(err.value)  # degenerate.json too, under strict
    assert _tree_digest(tmp_path) == before


def test_folder_with_scene_layout_skips_other_json(tmp_path):
    scene = tmp_path / "scene_000001"
    scene.mkdir()
    for name in ("mixed.json", "mixed.png"):
        shutil.copy(FIXTURES / name, scene / name)
    (scene / "mixed.json").rename(scene / "scene_000001.json")
    (scene / "meta.json").write_text("{}")
    (tmp_path / "._photo.json").write_bytes(b"\x00\x05\x16\x07")  # a macOS resource fork
    hidden = tmp_path / ".scene_000002.tmp"  # a half-written scene folder
    hidden.mkdir()
    (hidden / ".scene_000002.tmp.json").write_text("{")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", LabelmeWarning)
        report = load_labelme_folder(tmp_path)
    assert [s.json_path.name for s in report.samples] == ["scene_000001.json"] and report.ok


def test_missing_or_empty_folder(tmp_path):
    with pytest.raises(DataError, match="does not exist"):
        load_labelme_folder(tmp_path / "nope")
    with pytest.raises(DataError, match="has no .json label files"):
        load_labelme_folder(tmp_path)
