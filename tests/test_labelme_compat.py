"""LabelMe files as they come from the field: random shapes against labelme, old/Windows files, EXIF photos,
class maps from Hydra configs."""

import io
import json
import warnings
from pathlib import Path

import numpy as np
import PIL.Image
import pytest
from labelme._label_file import LabelFile
from labelme.utils import shapes_to_label
from omegaconf import OmegaConf

from datasets._masks import encode_mask_png
from datasets.labelme import DEFAULT_CLASS_NAMES, LabelmeWarning, load_labelme, write_labelme

FIXTURES = Path(__file__).parent / "fixtures" / "labelme"


def random_shapes(rng: np.random.Generator, h: int, w: int, n: int) -> list[dict]:
    """Random polygons, rectangles, circles, oriented rectangles and masks, some reaching outside the image,
    with a few shared (label, group_id) keys so that shapes merge and overlap."""
    shapes = []
    for _ in range(n):
        kind = rng.choice(["polygon", "rectangle", "circle", "oriented_rectangle", "mask"])
        label = str(rng.choice(DEFAULT_CLASS_NAMES[:4]))
        group_id = int(rng.integers(0, 3)) if rng.random() < 0.5 else None
        centre = rng.uniform([-5, -5], [w + 5, h + 5])
        shape = {"label": label, "group_id": group_id, "shape_type": kind, "flags": {}, "description": ""}
        if kind == "polygon":
            k = int(rng.integers(3, 9))
            angles = np.sort(rng.uniform(0, 2 * np.pi, k))
            radii = rng.uniform(2, 15, k)
            pts = centre + np.stack([np.cos(angles), np.sin(angles)], 1) * radii[:, None]
        elif kind == "rectangle":
            pts = np.stack([centre, centre + rng.uniform(-15, 15, 2)])
        elif kind == "circle":
            pts = np.stack([centre, centre + rng.uniform(-9, 9, 2)])
        elif kind == "oriented_rectangle":
            a, (lx, ly) = rng.uniform(0, np.pi), rng.uniform(2, 12, 2)
            u, v = np.array([np.cos(a), np.sin(a)]) * lx, np.array([-np.sin(a), np.cos(a)]) * ly
            pts = np.stack([centre - u - v, centre + u - v, centre + u + v, centre - u + v])
        else:
            x1, y1 = rng.integers(0, [w - 8, h - 8])
            crop = rng.random((int(rng.integers(2, 8)), int(rng.integers(2, 8)))) < 0.6
            crop[0, 0] = True
            pts = np.array([[x1, y1], [x1 + crop.shape[1] - 1, y1 + crop.shape[0] - 1]], float)
            shape["mask"] = encode_mask_png(crop)
        shape["points"] = pts.round(2).tolist()
        shapes.append(shape)
    return shapes


@pytest.mark.parametrize("seed", range(6))
def test_random_shapes_equal_labelme_shapes_to_label(tmp_path, seed):
    rng = np.random.default_rng(seed)
    h, w = int(rng.integers(20, 70)), int(rng.integers(20, 90))
    PIL.Image.fromarray(np.zeros((h, w, 3), np.uint8)).save(tmp_path / "r.png")
    path = write_labelme(tmp_path / "r.json", random_shapes(rng, h, w, 25), tmp_path / "r.png", h, w)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", LabelmeWarning)
        sample = load_labelme(path, load_image=False)
    _, ins = shapes_to_label(
        (h, w), LabelFile(str(path)).shapes, {n: i for i, n in enumerate(DEFAULT_CLASS_NAMES)}
    )
    # labelme numbers every instance; ours drops the ones left without pixels, keeping the order
    labelme_masks = [ins == k for k in range(1, ins.max() + 1) if (ins == k).any()]
    assert len(sample) == len(labelme_masks) > 3
    for ours, theirs in zip(sample.masks, labelme_masks):
        assert np.array_equal(ours, theirs)


def test_instance_order_follows_first_appearance_even_of_a_skipped_shape(tmp_path):
    shapes = [
        {
            "label": "Amo",
            "group_id": 1,
            "shape_type": "polygon",
            "points": [[-30, -30], [-20, -30], [-20, -20]],
        },
        {"label": "Yun", "group_id": None, "shape_type": "rectangle", "points": [[2, 2], [10, 10]]},
        {"label": "Amo", "group_id": 1, "shape_type": "polygon", "points": [[20, 2], [30, 2], [30, 12]]},
    ]
    PIL.Image.fromarray(np.zeros((20, 40, 3), np.uint8)).save(tmp_path / "o.png")
    path = write_labelme(tmp_path / "o.json", shapes, tmp_path / "o.png", 20, 40)
    with pytest.warns(LabelmeWarning, match="shape 0 .* lies entirely outside"):
        sample = load_labelme(path)
    _, ins = shapes_to_label((20, 40), LabelFile(str(path)).shapes, {"Amo": 1, "Yun": 2})
    assert sample.labels == ["Amo", "Yun"]
    assert np.array_equal(sample.masks[0], ins == 1) and np.array_equal(sample.masks[1], ins == 2)


def test_old_labelme_file_with_windows_image_path_and_no_shape_type(tmp_path):
    (tmp_path / "images").mkdir()
    PIL.Image.fromarray(np.zeros((30, 40, 3), np.uint8)).save(tmp_path / "images" / "a.jpg")
    (tmp_path / "labels").mkdir()
    raw = {
        "version": "3.16.2",
        "flags": {},
        "lineColor": [0, 255, 0, 128],
        "fillColor": [255, 0, 0, 128],
        "shapes": [
            {"label": "Amo", "points": [[2, 2], [20, 3], [18, 20]], "line_color": None, "fill_color": None}
        ],
        "imagePath": "..\\images\\a.jpg",
        "imageData": None,
        "imageHeight": 30,
        "imageWidth": 40,
    }
    path = tmp_path / "labels" / "a.json"
    path.write_text(json.dumps(raw))
    sample = load_labelme(path)
    assert sample.image_path.resolve() == (tmp_path / "images" / "a.jpg").resolve()
    assert sample.labels == ["Amo"] and sample.group_ids == [None] and sample.masks[0, 10, 10]


@pytest.mark.parametrize("fmt", ["JPEG", "PNG"])
def test_exif_rotated_photo_has_the_size_labelme_shows(tmp_path, fmt):
    exif = PIL.Image.Exif()
    exif[0x0112] = 6  # rotate 90 degrees clockwise to display
    buf = io.BytesIO()
    PIL.Image.fromarray(np.zeros((20, 30, 3), np.uint8)).save(buf, format=fmt, exif=exif.tobytes())
    (tmp_path / "p.img").write_bytes(buf.getvalue())
    path = write_labelme(tmp_path / "p.json", [], tmp_path / "p.img", height=30, width=20)
    LabelFile(str(path))  # labelme checks imageHeight/imageWidth against the oriented image
    assert load_labelme(path).image.shape == (30, 20, 3)
    sample = load_labelme(path, load_image=False)
    assert (sample.height, sample.width) == (30, 20)


def test_class_map_from_a_hydra_config():
    cfg = OmegaConf.create({"names": ["Yin", "Amo"], "ids": {"Yin": 4, "Amo": 9}})
    assert load_labelme(FIXTURES / "embedded.json", class_map=cfg.names).class_ids.tolist() == [0, 1]
    assert load_labelme(FIXTURES / "embedded.json", class_map=cfg.ids).class_ids.tolist() == [4, 9]
