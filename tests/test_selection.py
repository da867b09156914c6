"""Grasp selection by mask completeness (inference.selection): an uncovered drug outranks a covered one."""

import numpy as np
import pytest

from inference.selection import GraspSelector, Instance, SelectionWeights, candidate_faces, oracle_rank
from sim_datagen.catalog import load_catalog

F = 615.0
K = np.array([[F, 0, 320.0], [0, F, 240.0], [0, 0, 1.0]])
CAM_Z = 0.65
T_WORLD_CAM = np.eye(4)
T_WORLD_CAM[:3, :3] = np.diag([1.0, -1.0, -1.0])  # looking straight down
T_WORLD_CAM[2, 3] = CAM_Z


def _box(img, depth, label, k, x0, y0, length_m, width_m, top_m, colour):
    """Paint a box lying flat (top face length x width at height top_m) centred at pixel (x0, y0)."""
    z = CAM_Z - top_m
    hl, hw = length_m * F / z / 2, width_m * F / z / 2
    ys, xs = np.mgrid[0:480, 0:640]
    m = (np.abs(xs - x0) <= hl) & (np.abs(ys - y0) <= hw)
    img[m] = colour
    depth[m] = z
    label[m] = k


@pytest.fixture
def pile():
    """A: an isolated Amo box; B: an Amo box with a Ban box (C) lying across half of it."""
    img = np.full((480, 640, 3), 200, np.uint8)
    depth = np.full((480, 640), CAM_Z, np.float32)
    label = np.zeros((480, 640), np.int32)
    _box(img, depth, label, 1, 180, 240, 0.095, 0.050, 0.020, (30, 110, 190))  # A
    _box(img, depth, label, 2, 440, 240, 0.095, 0.050, 0.020, (30, 110, 190))  # B
    _box(img, depth, label, 3, 470, 240, 0.060, 0.095, 0.050, (220, 30, 40))  # C on B (top at 50 mm)
    depth += np.random.default_rng(0).normal(0, 0.0005, depth.shape).astype(np.float32)
    names = {1: "Amo", 2: "Amo", 3: "Ban"}
    insts = [Instance(label == k, names[k], group_id=k) for k in (1, 2, 3)]
    return insts, img, depth


def test_uncovered_drug_outranks_covered(pile):
    insts, img, depth = pile
    sel = GraspSelector(load_catalog())
    scores = sel.score(insts, img, depth, K, T_WORLD_CAM)
    a, b, c = scores
    assert a.visibility > 0.9 and c.visibility > 0.9  # whole top faces: mask area ~ the catalog face area
    assert b.visibility < 0.75  # about half of B is hidden under C
    assert b.overlap > 0.1 and a.overlap == 0.0 and c.overlap == 0.0  # only B has a higher neighbour
    assert c.height > b.height  # C lies on B
    order = sel.rank(scores)
    assert order.index(1) == 2  # the covered drug is picked last
    assert a.total > b.total and c.total > b.total


def test_visibility_uses_measured_depth(pile):
    """The same mask seen nearer the camera (a larger expected area) is less complete."""
    insts, img, depth = pile
    sel = GraspSelector(load_catalog())
    far = sel.score(insts[:1], img, depth, K, T_WORLD_CAM)[0]
    near = sel.score(insts[:1], img, depth - 0.1, K, T_WORLD_CAM)[0]
    assert near.visibility < 0.8 * far.visibility


def test_no_valid_depth_gives_no_visibility(pile):
    insts, img, depth = pile
    s = GraspSelector(load_catalog()).score(insts[:1], img, np.full_like(depth, np.nan), K, T_WORLD_CAM)[0]
    assert s.visibility == 0.0 and np.isnan(s.depth_m)


def test_faces_and_weights_config():
    amo = {s.short: s for s in load_catalog()}["Amo"]
    areas = sorted(f[3] for f in candidate_faces(amo))
    assert np.allclose(areas, [0.05 * 0.02, 0.095 * 0.02, 0.095 * 0.05])
    with pytest.raises(ValueError, match="unknown key"):
        SelectionWeights.from_config({"w_visibility": 1.0})


def test_oracle_rank_prefers_on_top_then_completeness():
    m = np.zeros((4, 4), bool)
    insts = [Instance(m, "Amo", completeness=0.9, on_top=False), Instance(m, "Amo", completeness=0.6, on_top=True),
             Instance(m, "Amo", completeness=1.0, on_top=True)]
    assert oracle_rank(insts) == [2, 1, 0]
