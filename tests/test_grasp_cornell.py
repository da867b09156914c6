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
