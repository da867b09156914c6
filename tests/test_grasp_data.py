"""Grasp labels: AGA maps by mode, augmentation consistency, targets from meta.json + LabelMe, the input forms."""

import math

import albumentations as A
import cv2
import numpy as np
import pytest

from datasets.grasp_crop import isolate_target, letterbox_scene, network_input, target_problem
from datasets.grasp_data import GraspDataModule, scene_targets
from datasets.grasp_maps import (
    GraspLabel,
    angle_bin,
    angle_bins,
    rect_corners,
    render_aga_maps,
    render_grconv_maps,
)
from datasets.grasp_transforms import GraspAugConfig, apply_grasp_augment, build_grasp_augment
from tests.grasp_scenes import make_grasp_scenes


@pytest.fixture(scope="module")
def scenes(tmp_path_factory):
    return make_grasp_scenes(tmp_path_factory.mktemp("grasp") / "set", n=6)


def test_symmetric_map_has_theta_and_theta_plus_pi():
    g = GraspLabel(32.0, 30.0, 0.3, 40.0, 10.0, "symmetric")
    m = render_aga_maps([g], (64, 64), band_length=0.5, band_thickness=0.8)
    bins = angle_bins(m["angle_code"])  # (120, H, W)
    assert m["confidence"][30, 32] == 1 and m["confidence"][5, 5] == 0
    on = set(np.flatnonzero(bins[:, 30, 32]).tolist())
    assert on == {angle_bin(0.3), angle_bin(0.3 + math.pi)} == {5, 65}
    assert bins[:, 5, 5].sum() == 0
    assert m["width"][30, 32] == pytest.approx(40 / 200) and m["width"][5, 5] == 0
    # the band runs along the closing line: 0.5 x 40 px long, 0.8 x 10 px thick
    d = np.array([math.cos(0.3), math.sin(0.3)])
    along = np.round(np.array([32, 30]) + d * 8).astype(int)
    across = np.round(np.array([32, 30]) + np.array([-d[1], d[0]]) * 8).astype(int)
    assert m["confidence"][along[1], along[0]] == 1 and m["confidence"][across[1], across[0]] == 0


def test_unconstrained_map_has_all_bins_and_grconv_middle_third():
    g = GraspLabel(20.0, 20.0, 1.0, 30.0, 12.0, "unconstrained")
    bins = angle_bins(render_aga_maps([g], (40, 40))["angle_code"])
    assert bins[:, 20, 20].sum() == 120
    gr = render_grconv_maps([GraspLabel(20.0, 20.0, 0.0, 30.0, 12.0)], (40, 40))
    assert gr["q"][20, 20] == 1 and gr["q"][20, 20 + 4] == 1 and gr["q"][20, 20 + 7] == 0  # 10 px long
    assert gr["cos"][20, 20] == pytest.approx(1.0) and gr["width"][20, 20] == pytest.approx(30 / 150)


def _bar(angle, size=128, length=64.0, thick=18.0):
    img = np.zeros((size, size, 3), np.uint8)
    m = np.zeros((size, size), np.uint8)
    c = size / 2 - 6
    cv2.fillConvexPoly(m, np.round(rect_corners(c, c + 4, angle, length, thick)).astype(np.int32), 1)
    img[m > 0] = (200, 120, 40)
    g = GraspLabel(c, c + 4, (angle + math.pi / 2) % math.pi, thick, 10.0, "symmetric")
    return img, m.astype(bool), g


def _measured_grasp(mask):
    """The grasp re-derived from the transformed object itself: across the bar's principal axis."""
    ys, xs = np.nonzero(mask)
    pts = np.stack([xs, ys], 1).astype(float)
    c = pts.mean(0)
    evals, evecs = np.linalg.eigh(np.cov((pts - c).T))
    axis = evecs[:, 1]
    thick = math.sqrt(12 * evals[0])  # a uniform bar of thickness t has variance t^2 / 12 across
    return GraspLabel(c[0], c[1], math.atan2(axis[1], axis[0]) % math.pi + math.pi / 2, thick, 10.0)


@pytest.mark.parametrize("flip", [False, True])
def test_augmented_maps_match_labels_rederived_from_the_transformed_object(flip):
    cfg = GraspAugConfig(rotate_deg=30, scale=(0.9, 1.1), p_affine=1.0, fliplr=float(flip), flipud=0.0, p_colour=1.0)
    aug = build_grasp_augment(cfg)
    for seed in range(6):
        aug.set_random_seed(seed)
        img, mask, g = _bar(0.4 + 0.3 * seed)
        out_img, out_mask, out_g, _ = apply_grasp_augment(aug, img, mask, [g])
        assert (out_img[~out_mask] == 0).all()  # colour jitter never leaks into the fill
        ref = _measured_grasp(out_mask)
        got = out_g[0]
        assert math.hypot(got.cx - ref.cx, got.cy - ref.cy) < 1.5
        d = abs((got.angle - ref.angle + math.pi / 2) % math.pi - math.pi / 2)
        assert d < math.radians(3), (seed, got.angle, ref.angle)
        ref0 = _measured_grasp(mask)  # the same measurement before the transform: the scale must agree
        assert got.width / g.width == pytest.approx(ref.width / ref0.width, abs=0.04)
        # the maps drawn from the transformed labels = the maps of the re-derived rectangle
        m_got = render_aga_maps(out_g, mask.shape)
        m_ref = render_aga_maps([GraspLabel(ref.cx, ref.cy, ref.angle, ref.width, got.jaw)], mask.shape)
        inter = (m_got["confidence"] * m_ref["confidence"]).sum()
        union = np.maximum(m_got["confidence"], m_ref["confidence"]).sum()
        assert inter / union > 0.6
        y, x = int(round(got.cy)), int(round(got.cx))
        b_got = set(np.flatnonzero(angle_bins(m_got["angle_code"][y, x])).tolist())
        b_ref = set(np.flatnonzero(angle_bins(m_ref["angle_code"][y, x])).tolist())
        assert len(b_got) == 2 and min(abs(a - b) % 118 for a in b_got for b in b_ref) <= 1


def test_flip_mirrors_the_angle():
    img, mask, g = _bar(0.5)
    aug = A.Compose([A.HorizontalFlip(p=1.0)], keypoint_params=A.KeypointParams(format="xy", remove_invisible=False),
                    additional_targets={"depth": "mask"})  # fmt: skip
    _, _, out, _ = apply_grasp_augment(aug, img, mask, [g])
    assert out[0].angle == pytest.approx((math.pi - g.angle) % math.pi, abs=1e-3)
    assert out[0].cx == pytest.approx(img.shape[1] - 1 - g.cx, abs=1.01)


def test_targets_positives_and_skip_counts(scenes):
    recs = scene_targets(scenes / "scene_000000")
    assert [len(r.positives) for r in recs] == [3, 0]
    assert recs[0].patch_mask.any() and (recs[0].patch[~recs[0].patch_mask] == 0).all()
    dm = GraspDataModule(str(scenes), size=64, num_workers=0, batch_size=2)
    dm.setup()
    s = dm.summaries["train"]  # scenes 0..3: scene 0 loses one target, scene 1 both
    assert (s.scenes, s.targets, s.kept, s.no_positive_targets, s.no_positive_scenes) == (4, 8, 5, 3, 1)
    assert "skipped 3 targets and 1 scenes with no positive grasp" in s.line()
    batch = next(iter(dm.train_dataloader()))
    assert batch["image"].shape == (2, 3, 64, 64) and batch["confidence"].shape == (2, 64, 64)
    assert batch["grasps"].shape[-1] == 6 and (batch["n_grasps"] > 0).all()


def test_scene_form_letterboxes_every_positive(scenes):
    dm = GraspDataModule(str(scenes), form="scene", size=64, num_workers=0)
    dm.setup()
    assert dm.summaries["train"].kept == 3  # scene 1 has no positive at all
    img, mask, grasps, _ = dm.dataset("train").canvas(0)
    assert img.shape == (64, 64, 3) and len(grasps) == 3  # scene 0: only instance 1 is positive
    assert grasps[0].width == pytest.approx(16 * 64 / 160, rel=1e-6)


def test_isolate_target_offsets_fill_and_padding():
    rgb = np.random.default_rng(0).integers(1, 255, (48, 64, 3), dtype=np.uint8)
    mask = np.zeros((48, 64), bool)
    mask[2:10, 50:60] = True  # near the top-right corner: the crop leaves the frame
    c = isolate_target(rgb, mask, size=32, fill=7)
    ox, oy = c.offset_xy
    assert (ox, oy) == (54 - 16, 6 - 16)  # mask box centre (54.5, 5.5), rounded half to even
    ys, xs = np.nonzero(c.mask)
    assert (c.image[ys, xs] == rgb[ys + oy, xs + ox]).all()
    assert (c.image[~c.mask] == 7).all()
    assert target_problem(np.zeros((4, 4), bool)) == "empty target mask"
    edge = np.zeros((20, 20), bool)
    edge[0:5, 5:9] = True
    assert "border" in target_problem(edge) and target_problem(mask) is None


def test_letterbox_and_network_input():
    rgb = np.full((48, 64, 3), 200, np.uint8)
    img, scale, (px, py), d = letterbox_scene(rgb, 32, depth=np.full((48, 64), 0.5, np.float32))
    assert img.shape == (32, 32, 3) and scale == 0.5 and (px, py) == (0, 4)
    assert np.isnan(d[0, 0]) and d[10, 10] == 0.5
    x = network_input(img, d)
    assert x.shape == (4, 32, 32) and abs(float(x[:3].mean())) < 1e-6 and x[3, 0, 0] == 0


def test_corrupt_scenes_are_named_and_the_split_keeps_the_good_ones(tmp_path):
    """Regression (reliability suite): NaN angles, 8-bit depth, a truncated image are DataErrors naming the
    file/field, and load_split reports them (count + names) while loading the good scenes unchanged."""
    import json

    from datasets.errors import DataError

    root = make_grasp_scenes(tmp_path / "set", n=6)
    good = [scene_targets(root / f"scene_{i:06d}") for i in (0, 1)]
    meta_path = root / "scene_000002" / "meta.json"
    meta = json.loads(meta_path.read_text())
    meta["instances"][0]["grasps"][0]["angle_rad"] = float("nan")
    meta_path.write_text(json.dumps(meta))
    rgb = (root / "scene_000003" / "rgb.png").read_bytes()
    (root / "scene_000003" / "rgb.png").write_bytes(rgb[: len(rgb) // 2])
    with pytest.raises(DataError, match=r"meta\.json.*angle_rad"):
        scene_targets(root / "scene_000002")
    with pytest.raises(DataError, match="scene_000003"):
        scene_targets(root / "scene_000003")
    d4 = root / "scene_000004"
    cv2.imwrite(str(d4 / "depth.png"), np.full((120, 160), 60, np.uint8))
    with pytest.raises(DataError, match=r"depth\.png.*uint8"):
        scene_targets(d4, depth=True)
    items, summ = GraspDataModule(str(root), size=64, num_workers=0).load_split("train")
    assert len(summ.bad) == 2 and "2 unreadable scene(s)" in summ.line()
    assert any("scene_000002" in b for b in summ.bad) and any("scene_000003" in b for b in summ.bad)
    want = [r for recs in good for r in recs if r.positives]
    assert summ.kept == len(want) and [(r.scene_dir, r.group_id) for r in items] == [(r.scene_dir, r.group_id) for r in want]
    assert all(np.array_equal(a.patch, b.patch) for a, b in zip(items, want))


def test_context_form_keeps_the_neighbours_near_the_target_and_adds_its_mask():
    """data.context_px > 0: pixels within context_px of the mask box keep their values, those beyond are fill;
    the dataset's input gets the target mask as its last channel."""
    rgb = np.random.default_rng(1).integers(1, 255, (48, 64, 3), dtype=np.uint8)
    mask = np.zeros((48, 64), bool)
    mask[20:28, 20:30] = True
    c = isolate_target(rgb, mask, size=48, fill=7, context_px=4)
    ox, oy = c.offset_xy
    assert (c.image[16 - oy, 16 - ox] == rgb[16, 16]).all()  # a neighbour 4 px off the box: kept
    assert (c.image[15 - oy, 16 - ox] == 7).all() and not c.kept[15 - oy, 16 - ox]  # 5 px off: fill
    assert c.mask.sum() == mask.sum() and c.kept[c.mask].all()
    paper = isolate_target(rgb, mask, size=48, fill=7)
    assert (paper.image[16 - oy, 16 - ox] == 7).all() and (paper.kept == paper.mask).all()
    x = network_input(c.image, mask=c.mask)
    assert x.shape == (4, 48, 48) and (x[3] == c.mask).all()


def test_context_dataset_items(scenes):
    dm = GraspDataModule(str(scenes), size=64, num_workers=0, batch_size=2, context_px=6)
    dm.setup()
    img, mask, _, _ = dm.dataset("train").canvas(0)
    paper = GraspDataModule(str(scenes), size=64, num_workers=0)
    paper.setup()
    p_img, p_mask, _, _ = paper.dataset("train").canvas(0)
    assert (mask == p_mask).all() and (img[mask] == p_img[mask]).all()
    assert (p_img[~p_mask] == 0).all() and (img[~mask] != 0).any()  # the surroundings are visible
    item = dm.dataset("train")[0]
    assert item["image"].shape == (4, 64, 64) and set(np.unique(item["image"][3].numpy())) <= {0.0, 1.0}
    assert "context6" in dm.data_version
    assert "grasp labels v1)" in dm.data_version  # these metas carry no grasp_labels: version 1
    # the training augmentation keeps the context too (it once re-filled everything outside the mask after
    # the warp, so the net trained on masked crops and was validated on context crops)
    x = dm.dataset("train", train=True)[0]["image"].numpy()
    rgb, target = x[:3], x[3] > 0.5
    fill = rgb[:, 0, 0][:, None]  # the corner is beyond the context box: fill
    assert (np.abs(rgb[:, ~target] - fill) > 1e-6).any(axis=0).sum() > 50


def test_data_version_names_the_grasp_labels_version(tmp_path):
    """The model card's data_version says which grasp labels (sim_datagen.grasps.GRASP_LABELS_VERSION) a net learnt."""
    import json

    root = make_grasp_scenes(tmp_path / "set", n=3)
    metas = sorted(root.glob("*/meta.json"))
    for i, path in enumerate(metas):
        meta = json.loads(path.read_text())
        meta["grasp_labels"] = 2 if i else 1
        path.write_text(json.dumps(meta))
    dm = GraspDataModule(str(root), size=64, num_workers=0)
    dm.setup()
    assert dm.data_version.endswith("grasp labels v1+v2)")  # a half-relabelled set shows as mixed
