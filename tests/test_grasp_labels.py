"""The grasp labels' finger test (``sim_datagen.grasps.image_grasps``) and ``python -m sim_datagen.relabel``."""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import cv2
import numpy as np
import pytest
from hydra import compose, initialize_config_dir

from sim_datagen.catalog import load_catalog
from sim_datagen.grasps import GRASP_LABELS_VERSION, GraspParams, image_grasps

CONF = str(Path(__file__).resolve().parent.parent / "conf")
K = np.array([[600.0, 0.0, 320.0], [0.0, 600.0, 240.0], [0.0, 0.0, 1.0]])
T_DOWN = np.eye(4)  # a camera 0.6 m above the tray floor, looking straight down (OpenCV axes)
T_DOWN[:3, :3] = np.diag([1.0, -1.0, -1.0])
T_DOWN[2, 3] = 0.6


def _flat_box_scene():
    """A box lying flat at the tray centre: (spec, pos, R, visible mask, depth) with depth = the floor (0.6 m)
    everywhere except the box's top face."""
    spec = next(s for s in load_catalog() if s.shape == "box")
    hx = spec.half_extents_m
    pos, R = np.array([0.0, 0.0, hx[2]]), np.eye(3)
    depth = np.full((480, 640), 0.6, np.float32)
    corners = np.array([[sx * hx[0], sy * hx[1], 2 * hx[2]] for sx, sy in ((-1, -1), (1, -1), (1, 1), (-1, 1))])
    uv = np.round(corners[:, :2] * np.array([600.0, -600.0]) / (0.6 - 2 * hx[2]) + [320.0, 240.0]).astype(np.int32)
    top = np.zeros((480, 640), np.uint8)
    cv2.fillConvexPoly(top, uv, 1)
    visible = top.astype(bool)
    depth[visible] = 0.6 - 2 * hx[2]
    return spec, pos, R, visible, depth


def _footprint_centre(g: dict, gp: GraspParams) -> tuple[int, int]:
    half_px = (g["width_m"] / 2 + gp.finger_clearance_m + gp.finger_thickness_m / 2) * K[0, 0] / g["depth_m"]
    u = g["center_px"][0] + math.cos(g["angle_rad"]) * half_px
    v = g["center_px"][1] + math.sin(g["angle_rad"]) * half_px
    return int(round(u)), int(round(v))


def test_own_pixels_in_a_footprint_do_not_block_but_a_neighbours_do():
    gp = GraspParams()
    spec, pos, R, visible, depth = _flat_box_scene()
    covered = np.zeros_like(visible)
    free = image_grasps(spec, pos, R, gp, K, T_DOWN, visible, covered, depth)
    assert free and all(g["collision_free"] for g in free)
    u, v = _footprint_centre(free[0], gp)
    patch = (slice(v - 1, v + 2), slice(u - 1, u + 2))
    raised = depth.copy()
    raised[patch] = free[0]["depth_m"]  # something level with the top face, inside one finger footprint
    own = visible.copy()
    own[patch] = True  # ... that is the target itself (a side face seen in perspective)
    g_own = image_grasps(spec, pos, R, gp, K, T_DOWN, own, covered, raised)[0]
    g_other = image_grasps(spec, pos, R, gp, K, T_DOWN, visible, covered, raised)[0]  # ... or a neighbour
    assert g_own["collision_free"]
    assert not g_other["collision_free"]


@pytest.fixture(scope="module")
def small_set(tmp_path_factory):
    from sim_datagen.run import run

    out = tmp_path_factory.mktemp("relabel") / "set"
    with initialize_config_dir(config_dir=CONF, version_base="1.3"):
        cfg = compose(config_name="datagen", overrides=[f"out={out}", "n_scenes=3", "progress=false", "preview=0",
                                                       "seed=3"])  # fmt: skip
    run(cfg)
    return out


def _relabel_cfg(root: Path, *overrides: str):
    with initialize_config_dir(config_dir=CONF, version_base="1.3"):
        return compose(config_name="relabel", overrides=[f"root={root}", "progress=false", *overrides])


def test_relabel_reproduces_current_labels_and_rewrites_old_ones(small_set, tmp_path):
    from sim_datagen.relabel import run

    root = tmp_path / "set"
    shutil.copytree(small_set, root)
    scenes = sorted(root.glob("scene_*"))
    before = {d.name: json.loads((d / "meta.json").read_text()) for d in scenes}
    assert all(m["grasp_labels"] == GRASP_LABELS_VERSION for m in before.values())
    # scenes at the current version are skipped; forced, the re-render gives back the very same labels
    assert run(_relabel_cfg(root)).skipped_current == len(scenes)
    stats = run(_relabel_cfg(root, "force=true"))
    assert stats.relabelled == len(scenes) and not stats.bad
    assert stats.blocked_to_free == stats.free_to_blocked == stats.on_top_changed == 0
    # an old-version scene with every grasp marked blocked gets its free grasps back
    d = scenes[0]
    meta = json.loads((d / "meta.json").read_text())
    meta.pop("grasp_labels")
    n_free = sum(g["collision_free"] for i in meta["instances"] for g in i["grasps"])
    for inst in meta["instances"]:
        for g in inst["grasps"]:
            g["collision_free"] = False
    (d / "meta.json").write_text(json.dumps(meta))
    stats = run(_relabel_cfg(root))
    assert stats.relabelled == 1 and stats.blocked_to_free == n_free > 0
    assert json.loads((d / "meta.json").read_text()) == before[d.name] | {"grasp_labels": GRASP_LABELS_VERSION}


def test_relabel_reports_a_scene_that_does_not_reproduce_and_leaves_it(small_set, tmp_path):
    from sim_datagen.relabel import run

    root = tmp_path / "set"
    shutil.copytree(small_set, root)
    d = sorted(root.glob("scene_*"))[1]
    meta = json.loads((d / "meta.json").read_text())
    meta.pop("grasp_labels")
    meta["instances"][0]["visible_px"] += 5000  # not what its poses render
    text = json.dumps(meta)
    (d / "meta.json").write_text(text)
    (root / "scene_000000" / "meta.json").write_text("{not json")
    stats = run(_relabel_cfg(root, "force=true"))
    assert len(stats.bad) == 2 and any("visible_px" in b and d.name in b for b in stats.bad)
    assert any("scene_000000" in b for b in stats.bad)
    assert (d / "meta.json").read_text() == text  # left as it was
    assert stats.relabelled == 1


def test_relabel_with_denser_candidates_keeps_the_old_ones_and_records_them(small_set, tmp_path):
    """grasps.n_along=7 on a set written with 3: every old candidate is still there with its flags, the new ones
    lie between them, each scene records its candidate parameters, and a re-run skips them."""
    from sim_datagen.relabel import run

    root = tmp_path / "set"
    shutil.copytree(small_set, root)
    scenes = sorted(root.glob("scene_*"))
    before = {d.name: json.loads((d / "meta.json").read_text()) for d in scenes}
    stats = run(_relabel_cfg(root, "grasps.n_along=7"))
    assert stats.relabelled == len(scenes) and not stats.bad and stats.added > 0
    assert stats.blocked_to_free == stats.free_to_blocked == stats.on_top_changed == 0
    for d in scenes:
        meta = json.loads((d / "meta.json").read_text())
        assert meta["grasp_candidates"] == {"n_along": 7, "n_angles_unconstrained": 3}
        for old, new in zip(before[d.name]["instances"], meta["instances"]):
            by_centre = {tuple(round(c, 1) for c in g["center_px"]): g for g in new["grasps"]}
            for g in old["grasps"]:
                assert by_centre[tuple(round(c, 1) for c in g["center_px"])] == g
            sym_old = sum(g["mode"] == "symmetric" for g in old["grasps"])
            sym_new = sum(g["mode"] == "symmetric" for g in new["grasps"])
            assert sym_old <= sym_new <= 7 * max(sym_old, 1)  # 3 positions along a body -> 7 (those on the mask)
    assert run(_relabel_cfg(root, "grasps.n_along=7")).skipped_current == len(scenes)
    assert run(_relabel_cfg(root)).relabelled == 0  # the set's own config: n_along 3 -> not a subset: refused
