"""SR data: scene pairs via split files, any image folder degraded on the fly, aligned augmentation, bad input."""

import cv2
import numpy as np
import pytest

from datasets.errors import ConfigError, DataError
from datasets.sr_data import SRDataModule, SRPatchDataset, degrade, load_rgb


def _scene_image(h, w, seed):
    rng = np.random.default_rng(seed)
    img = np.full((h, w, 3), 60, np.uint8)
    for _ in range(6):
        x, y = int(rng.integers(0, w - 10)), int(rng.integers(0, h - 10))
        cv2.rectangle(img, (x, y), (x + 20, y + 12), tuple(int(v) for v in rng.integers(0, 255, 3)), -1)
    return img


def _write(path, rgb):
    cv2.imwrite(str(path), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))


def _make_scenes(root, n=5, hw=(96, 128)):
    (root / "splits").mkdir(parents=True)
    ids = []
    for i in range(n):
        scene = root / f"scene_{i:06d}"
        scene.mkdir()
        hr = _scene_image(*hw, i)
        _write(scene / "rgb.png", hr)
        _write(scene / "rgb_lr.png", degrade(hr, 2, 1.0, 2.0, seed=i))
        ids.append(scene.name)
    (root / "splits" / "train.txt").write_text("\n".join(ids[:3]) + "\n")
    (root / "splits" / "val.txt").write_text(f"{ids[3]}\n")
    (root / "splits" / "test.txt").write_text("4\n")  # bare numeric ids resolve too
    return ids


def test_scene_pairs_and_patch_shapes(tmp_path):
    _make_scenes(tmp_path)
    dm = SRDataModule(
        str(tmp_path), source="pairs", scale=2, patch_size=16, patches_per_image=4, batch_size=5
    )
    dm.setup("fit")
    dm.setup("test")
    assert [len(dm.pairs[s]) for s in ("train", "val", "test")] == [3, 1, 1]
    batch = next(iter(dm.train_dataloader()))
    assert batch["lr"].shape == (5, 3, 16, 16) and batch["hr"].shape == (5, 3, 32, 32)
    assert 0.0 <= float(batch["lr"].min()) and float(batch["hr"].max()) <= 1.0
    full = next(iter(dm.test_dataloader()))
    assert full["lr"].shape == (1, 3, 48, 64) and full["hr"].shape == (1, 3, 96, 128)
    assert "3/1/1" in dm.data_version


def test_augmentation_is_applied_identically_to_lr_and_hr():
    rng = np.random.default_rng(0)
    hr = rng.integers(0, 255, (64, 64, 3)).astype(np.uint8)
    lr = cv2.resize(hr, (32, 32), interpolation=cv2.INTER_AREA)  # exact 2x2 block means
    ds = SRPatchDataset([(lr, hr)], scale=2, patch_size=16, patches_per_image=40, augment=True)
    for i in range(40):
        item = ds[i]
        lr_p = item["lr"].numpy().transpose(1, 2, 0)
        hr_p = item["hr"].numpy().transpose(1, 2, 0)
        block_mean = hr_p.reshape(16, 2, 16, 2, 3).mean((1, 3))
        assert np.abs(block_mean - lr_p).max() < 1.5 / 255


def test_missing_split_file_is_one_clear_error(tmp_path):
    with pytest.raises(DataError, match="splits"):
        SRDataModule(str(tmp_path), source="pairs").setup("fit")


def test_bad_scene_is_skipped_and_reported(tmp_path):
    ids = _make_scenes(tmp_path)
    (tmp_path / ids[1] / "rgb_lr.png").unlink()
    _write(tmp_path / ids[2] / "rgb_lr.png", np.zeros((10, 10, 3), np.uint8))  # not x2 of rgb.png
    dm = SRDataModule(str(tmp_path), source="pairs", patch_size=16)
    with pytest.warns(UserWarning, match="skipped 2"):
        dm.setup("fit")
    assert len(dm.pairs["train"]) == 1


def test_bad_config_values():
    with pytest.raises(ConfigError, match="data.source"):
        SRDataModule("x", source="zip")
    with pytest.raises(ConfigError, match="data.scale"):
        SRDataModule("x", scale=1)


def test_folder_source_converts_gray_alpha_16bit_and_skips_non_images(tmp_path):
    _write(tmp_path / "a.png", _scene_image(80, 100, 0))
    cv2.imwrite(str(tmp_path / "gray.png"), _scene_image(80, 100, 1)[..., 0])
    bgra = np.dstack([_scene_image(80, 100, 2), np.full((80, 100), 255, np.uint8)])
    cv2.imwrite(str(tmp_path / "alpha.png"), bgra)
    deep = _scene_image(81, 101, 3).astype(np.uint16) * 257  # 16-bit, odd size (cropped to even)
    cv2.imwrite(str(tmp_path / "deep.png"), deep)
    (tmp_path / "notes.txt").write_text("not an image")
    (tmp_path / "broken.png").write_bytes(b"\x89PNG garbage")
    for name in ("gray.png", "alpha.png", "deep.png"):
        img = load_rgb(tmp_path / name)
        assert img.dtype == np.uint8 and img.ndim == 3 and img.shape[2] == 3
    dm = SRDataModule(str(tmp_path), source="folder", patch_size=16, noise_sigma=2.0)
    with pytest.warns(UserWarning) as rec:
        dm.setup()
    message = " ".join(str(w.message) for w in rec)
    assert "notes.txt" in message and "broken.png" in message
    assert len(dm.pairs["train"]) == 4  # too few images for a 7:2:1 split: every split uses all of them
    for lr, hr in dm.pairs["train"]:
        assert hr.shape[0] == 2 * lr.shape[0] and hr.shape[1] == 2 * lr.shape[1]


def test_folder_split_is_seeded_7_2_1_and_disjoint(tmp_path):
    for i in range(10):
        _write(tmp_path / f"{i}.png", _scene_image(32, 32, i))
    dm = SRDataModule(str(tmp_path), source="folder", patch_size=8)
    dm.setup()
    sizes = [len(dm.pairs[s]) for s in ("train", "val", "test")]
    assert sizes == [7, 2, 1]
    hrs = [hr.tobytes() for s in ("train", "val", "test") for _, hr in dm.pairs[s]]
    assert len(set(hrs)) == 10


def test_folder_degradation_is_reproducible_and_blurs(tmp_path):
    for i in range(3):
        _write(tmp_path / f"{i}.png", _scene_image(64, 64, i))
    a, b = SRDataModule(str(tmp_path), source="folder"), SRDataModule(str(tmp_path), source="folder")
    a.setup("test")
    b.setup("test")
    assert np.array_equal(a.pairs["test"][0][0], b.pairs["test"][0][0])
    hr = _scene_image(64, 64, 7)
    plain = cv2.resize(hr, (32, 32), interpolation=cv2.INTER_AREA).astype(float)
    soft = degrade(hr, 2, blur_sigma=2.0, noise_sigma=0.0, seed=0).astype(float)
    assert np.abs(np.diff(soft, axis=1)).mean() < np.abs(np.diff(plain, axis=1)).mean()


def test_images_smaller_than_a_patch_are_padded(tmp_path):
    for i in range(3):
        _write(tmp_path / f"{i}.png", _scene_image(40, 30, i))  # LR 20x15 < 48x48 patch
    dm = SRDataModule(str(tmp_path), source="folder", patch_size=48, patches_per_image=2, batch_size=2)
    with pytest.warns(UserWarning, match="padded"):
        dm.setup("fit")
    batch = next(iter(dm.train_dataloader()))
    assert batch["lr"].shape == (2, 3, 48, 48) and batch["hr"].shape == (2, 3, 96, 96)


def test_empty_folder_is_one_clear_error(tmp_path):
    (tmp_path / "readme.md").write_text("nothing here")
    with pytest.raises(DataError, match="no usable"):
        SRDataModule(str(tmp_path), source="folder").setup("fit")


def test_lr_remade_from_hr_over_a_range_with_the_clean_image(tmp_path):
    """lr_source=degrade (experiment=sr_default): the LR is re-made from rgb.png, seeded per image; clean_fraction
    of the images are the clean x2 area downscale, the others blurred and noisy."""
    _make_scenes(tmp_path, n=5)

    def pairs(**kw):
        dm = SRDataModule(str(tmp_path), source="pairs", patch_size=16, lr_source="degrade", seed=3, **kw)
        dm.setup("fit")
        return dm, dm.pairs["train"] + dm.pairs["val"]

    def is_clean(lr, hr):
        return np.array_equal(
            lr, cv2.resize(hr, (hr.shape[1] // 2, hr.shape[0] // 2), interpolation=cv2.INTER_AREA)
        )

    dm, all_clean = pairs(blur_sigma=(0.0, 1.2), noise_sigma=(0.0, 4.0), clean_fraction=1.0)
    assert all(is_clean(lr, hr) for lr, hr in all_clean)
    assert "clean_fraction=1.0" in dm.data_version and "LR re-made" in dm.data_version
    _, never_clean = pairs(blur_sigma=(0.5, 1.2), noise_sigma=(1.0, 4.0), clean_fraction=0.0)
    assert not any(is_clean(lr, hr) for lr, hr in never_clean)
    from_file = [load_rgb(tmp_path / f"scene_{i:06d}" / "rgb_lr.png") for i in range(4)]
    assert not any(np.array_equal(a, lr) for a, (lr, _) in zip(from_file, never_clean))
    _, again = pairs(blur_sigma=(0.5, 1.2), noise_sigma=(1.0, 4.0), clean_fraction=0.0)
    assert all(np.array_equal(a[0], b[0]) for a, b in zip(never_clean, again))  # reproducible


def test_degrade_clean_fraction_draws_per_image():
    hr = _scene_image(64, 64, 0)
    clean = cv2.resize(hr, (32, 32), interpolation=cv2.INTER_AREA)
    flags = [
        np.array_equal(degrade(hr, 2, (0.5, 1.2), (1.0, 4.0), seed=s, clean_fraction=0.3), clean)
        for s in range(200)
    ]
    assert 0.2 < np.mean(flags) < 0.4
    # clean_fraction=0 keeps the old draws: the same LR as before the option existed
    assert np.array_equal(
        degrade(hr, 2, (0.5, 1.2), (1.0, 4.0), seed=7), degrade(hr, 2, (0.5, 1.2), (1.0, 4.0), 7, 0.0)
    )


def test_bad_lr_source_and_clean_fraction_name_the_key(tmp_path):
    with pytest.raises(ConfigError, match="data.lr_source"):
        SRDataModule(str(tmp_path), lr_source="rgb_lr")
    with pytest.raises(ConfigError, match="data.clean_fraction"):
        SRDataModule(str(tmp_path), lr_source="degrade", clean_fraction=1.5)


def test_procedural_textures_are_seeded_detailed_and_join_only_the_train_split(tmp_path):
    from datasets.sr_textures import FAMILIES, procedural_texture, procedural_textures

    a, b = procedural_textures(3, 64, seed=5), procedural_textures(3, 64, seed=5)
    assert all(np.array_equal(x, y) for x, y in zip(a, b))
    assert not np.array_equal(a[0], procedural_textures(1, 64, seed=6)[0])
    for family in FAMILIES:
        tex = procedural_texture(96, seed=1, family=family)
        assert tex.shape == (96, 96, 3) and tex.dtype == np.uint8
        # fine detail: the clean x2 area downscale + bicubic back loses a visible part of the signal
        back = cv2.resize(cv2.resize(tex, (48, 48), interpolation=cv2.INTER_AREA), (96, 96),
                          interpolation=cv2.INTER_CUBIC)
        assert np.abs(back.astype(float) - tex).mean() > 0.5, family
    with pytest.raises(ValueError, match="texture family"):
        procedural_texture(32, 0, family="marble")

    _make_scenes(tmp_path)
    dm = SRDataModule(str(tmp_path), source="pairs", patch_size=16, texture_images=4, texture_size=64,
                      lr_source="degrade", clean_fraction=1.0)
    dm.setup("fit")
    dm.setup("fit")  # a second setup does not add them twice
    assert [len(dm.pairs[s]) for s in ("train", "val")] == [3 + 4, 1]
    lr, hr = dm.pairs["train"][-1]
    assert lr.shape == (32, 32, 3) and hr.shape == (64, 64, 3)
    assert np.array_equal(lr, cv2.resize(hr, (32, 32), interpolation=cv2.INTER_AREA))  # clean_fraction=1
    assert "4 procedural textures 64px" in dm.data_version
    with pytest.raises(ConfigError, match="data.texture_images"):
        SRDataModule(str(tmp_path), texture_images=-1)


def test_softened_textures_are_a_seeded_share_and_leave_the_others_unchanged(tmp_path):
    from datasets.sr_textures import procedural_textures

    crisp = procedural_textures(40, 64, seed=3)
    soft = procedural_textures(40, 64, seed=3, soft_fraction=0.5)
    assert all(np.array_equal(x, y) for x, y in zip(soft, procedural_textures(40, 64, seed=3, soft_fraction=0.5)))
    changed = [not np.array_equal(c, s) for c, s in zip(crisp, soft)]
    assert 10 <= sum(changed) <= 30  # about half, drawn per texture
    detail = [np.abs(np.diff(t.astype(float), axis=1)).mean() for t in crisp]
    for c, s, d in zip(crisp, soft, detail):
        if not np.array_equal(c, s):
            assert np.abs(np.diff(s.astype(float), axis=1)).mean() < d  # a blur: less fine detail
    _make_scenes(tmp_path)
    dm = SRDataModule(str(tmp_path), source="pairs", patch_size=16, texture_images=4, texture_size=64,
                      texture_soft_fraction=0.5)
    assert "(0.5 softened)" in dm.data_version
    with pytest.raises(ConfigError, match="data.texture_soft_fraction"):
        SRDataModule(str(tmp_path), texture_soft_fraction=2.0)


def test_softened_train_hr_is_the_target_and_val_stays_as_rendered(tmp_path):
    """data.hr_soft_fraction: that share of the TRAIN scenes gets a blurred HR, and its LR is made from the blurred
    HR (the soft image is the truth); val / test keep the rendered HR."""
    from datasets.sr_data import soften_hr

    _make_scenes(tmp_path, n=5)
    kw = dict(source="pairs", patch_size=16, lr_source="degrade", clean_fraction=1.0, seed=3)
    crisp = SRDataModule(str(tmp_path), **kw)
    soft = SRDataModule(str(tmp_path), hr_soft_fraction=1.0, hr_soft_sigma=(1.6, 3.0), **kw)
    for dm in (crisp, soft):
        dm.setup("fit")
    for (_, hr_c), (lr_s, hr_s) in zip(crisp.pairs["train"], soft.pairs["train"]):
        assert np.abs(np.diff(hr_s.astype(float), axis=1)).mean() < np.abs(np.diff(hr_c.astype(float), axis=1)).mean()
        assert np.array_equal(lr_s, cv2.resize(hr_s, (hr_s.shape[1] // 2, hr_s.shape[0] // 2),
                                               interpolation=cv2.INTER_AREA))
    assert all(np.array_equal(a[1], b[1]) for a, b in zip(crisp.pairs["val"], soft.pairs["val"]))
    assert "train HR softened 1" in soft.data_version
    hr = _scene_image(64, 64, 0)
    flags = [not np.array_equal(soften_hr(hr, s, 0.3, (1.6, 3.0)), hr) for s in range(200)]
    assert 0.2 < np.mean(flags) < 0.4  # a seeded share, drawn per image
    assert soften_hr(hr, 0, 0.0, (1.6, 3.0)) is hr
    with pytest.raises(ConfigError, match="data.hr_soft_fraction"):
        SRDataModule(str(tmp_path), lr_source="degrade", hr_soft_fraction=1.5)
    with pytest.raises(ConfigError, match="lr_source=degrade"):
        SRDataModule(str(tmp_path), source="pairs", lr_source="file", hr_soft_fraction=0.5)
