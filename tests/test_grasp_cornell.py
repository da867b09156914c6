"""The Cornell reader: rectangles, NaN rows and wrong line counts skipped with a warning naming file and line."""

import math

import cv2
import numpy as np
import pytest

from datasets.cornell import CornellDataModule, CornellWarning, read_cpos


def _write(folder, idx, text, size=(96, 128)):
    cv2.imwrite(str(folder / f"pcd{idx:04d}r.png"), np.full((*size, 3), 120, np.uint8))
    (folder / f"pcd{idx:04d}cpos.txt").write_text(text)


RECT = "10 20\n40 20\n40 30\n10 30\n"  # opening 30 px along x, jaw 10 px


def test_rectangle_geometry(tmp_path):
    _write(tmp_path, 100, RECT)
    (g,) = read_cpos(tmp_path / "pcd0100cpos.txt")
    assert (g.cx, g.cy, g.width, g.jaw, g.mode) == (25.0, 25.0, 30.0, 10.0, "symmetric")
    assert g.angle == pytest.approx(0.0)


def test_nan_rows_and_wrong_line_counts_are_skipped_with_file_and_line(tmp_path):
    text = RECT + "NaN NaN\n5 5\n6 6\n7 7\n" + "0 0\n0 10\n5 10\n5 0\n" + "1 1\n2 2\n"
    _write(tmp_path, 101, text)
    path = tmp_path / "pcd0101cpos.txt"
    with pytest.warns(CornellWarning) as rec:
        labels = read_cpos(path)
    msgs = [str(w.message) for w in rec]
    assert any("line 5: NaN" in m and str(path) in m for m in msgs)
    assert any("not a multiple of 4" in m and "line 13" in m for m in msgs)
    assert len(labels) == 2 and labels[1].angle == pytest.approx(math.pi / 2)


def test_cornell_datamodule_crops_centred_on_the_rectangles(tmp_path):
    for i in range(10):
        _write(tmp_path, i, RECT)
    _write(tmp_path, 10, "NaN NaN\nNaN NaN\nNaN NaN\nNaN NaN\n")
    dm = CornellDataModule(str(tmp_path), size=64, num_workers=0, batch_size=2)
    with pytest.warns(CornellWarning):
        dm.setup()
    total = sum(s.scenes for s in dm.summaries.values())
    assert total == 11 and sum(s.no_positive_targets for s in dm.summaries.values()) == 1
    img, mask, grasps, _ = dm.dataset("train").canvas(0)
    assert img.shape == (64, 64, 3) and mask[40, 40] and not mask[0, 0]  # the crop leaves the image top-left
    assert (grasps[0].cx, grasps[0].cy) == (32.0, 32.0)


def test_corrupt_items_are_reported_and_the_good_ones_kept(tmp_path):
    """Regression (reliability suite): binary / UTF-16 rectangle files and a 1x1 image are DataErrors naming the
    file; rectangles outside the image or degenerate are skipped with a warning; load_split keeps the good items."""
    from datasets.errors import DataError

    for i in range(10):
        _write(tmp_path, i, RECT)
    (tmp_path / "pcd0100cpos.txt").write_bytes(np.random.default_rng(0).bytes(500))
    cv2.imwrite(str(tmp_path / "pcd0100r.png"), np.full((96, 128, 3), 120, np.uint8))
    _write(tmp_path, 101, "")
    (tmp_path / "pcd0101cpos.txt").write_bytes(RECT.encode("utf-16"))
    _write(tmp_path, 102, RECT, size=(1, 1))
    _write(tmp_path, 103, RECT.replace("40 ", "5000 "))
    _write(tmp_path, 104, "10 20\n" * 4)
    for idx in (100, 101):
        with pytest.raises(DataError, match=f"pcd0{idx}cpos.txt"):
            read_cpos(tmp_path / f"pcd0{idx}cpos.txt")
    for idx, why in ((103, "outside the 128x96 image"), (104, "degenerate")):
        with pytest.warns(CornellWarning, match=why):
            assert read_cpos(tmp_path / f"pcd0{idx}cpos.txt", (96, 128)) == []
    dm = CornellDataModule(str(tmp_path), size=64, num_workers=0)
    with pytest.warns(CornellWarning):
        dm.setup()
    bad = [b for s in dm.summaries.values() for b in s.bad]
    assert len(bad) == 3 and all(any(f"pcd0{i}" in b for b in bad) for i in (100, 101, 102))
    assert sum(len(v) for v in dm.items.values()) == 10  # the good items; 103/104 have no positive left
    assert sum(s.no_positive_targets for s in dm.summaries.values()) == 2
