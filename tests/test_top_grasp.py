"""inference.top_grasp: the depth's own grasp candidate on a target whose mask misses part of its top."""

from __future__ import annotations

import math

import numpy as np
import pytest

from inference.grasp_pose import grasp_to_world, world_to_pixel
from inference.top_grasp import across_the_top, world_heights

K = np.array([[615.0, 0.0, 320.0], [0.0, 615.0, 240.0], [0.0, 0.0, 1.0]])
T = np.eye(4)
T[:3, :3] = np.diag([1.0, -1.0, -1.0])  # looking straight down from 0.65 m
T[2, 3] = 0.65


def _scene(yaw_deg: float):
    """Depth of a 95 x 60 x 30 mm box on the floor, turned by ``yaw_deg``, and a mask of its middle third."""
    h, w = 480, 640
    uu, vv = np.meshgrid(np.arange(w, dtype=float), np.arange(h, dtype=float))
    a = math.radians(yaw_deg)

    def local(z):  # the box frame coordinates of each pixel's ray at height z
        x, y = (uu - K[0, 2]) * (0.65 - z) / K[0, 0], -(vv - K[1, 2]) * (0.65 - z) / K[1, 1]
        return x * math.cos(a) + y * math.sin(a), -x * math.sin(a) + y * math.cos(a)

    lx, ly = local(0.03)
    on_top = (np.abs(lx) <= 0.0475) & (np.abs(ly) <= 0.03)
    depth = np.where(on_top, 0.62, 0.65)
    mask = on_top & (np.abs(lx) <= 0.016)  # the segmenter saw only the printed band across the middle
    return depth, mask


def test_world_heights_match_the_planes():
    depth, _ = _scene(0.0)
    z = world_heights(depth, K, T)
    assert np.nanmax(np.abs(z[depth == 0.62] - 0.03)) < 1e-9 and np.nanmax(np.abs(z[depth == 0.65])) < 1e-9


def test_the_candidate_closes_across_the_whole_top_not_the_masked_band():
    for yaw in (0.0, 25.0, 70.0):
        depth, mask = _scene(yaw)
        g, region = across_the_top(mask, depth, K, T)
        assert region.sum() > 2.5 * mask.sum()  # the whole top, not the band
        g3 = grasp_to_world(g, depth, K, T, mask=region, margin_m=0.006)
        assert abs(g3.width_m - 0.06) < 0.003  # across the 60 mm side
        box_short_axis = math.radians(yaw) + math.pi / 2
        assert abs(math.sin(g3.yaw_rad - box_short_axis)) < 0.05
        assert g3.insertion_m > 0.02  # both fingers go down beside the box
        c = world_to_pixel(g3.surface_world, K, T)
        assert region[int(round(c[1])), int(round(c[0]))]


def test_no_valid_depth_gives_no_candidate():
    depth, mask = _scene(0.0)
    depth[:] = np.nan
    assert across_the_top(mask, depth, K, T) is None


def _grasp_along_the_length(mask):
    """What the grasp net did on the band: a candidate closing along the box's length (over the stroke)."""
    from inference.grasp_pose import Grasp2D

    ys, xs = np.nonzero(mask)
    return Grasp2D((float(xs.mean()), float(ys.mean())), 0.0, 40.0, 0.9)


@pytest.mark.parametrize("mode, source", [("off", None), ("span", "depth_top"), ("any", "depth_top")])
def test_choose_target_tries_the_depth_candidate_after_the_nets_candidates_span_the_length(mode, source):
    from fake_cell import FakeCell

    from inference.camera import Frame
    from inference.pipeline import NothingFound, Perception
    from inference.run import build_pipeline, load_config
    from inference.selection import Instance

    cell = FakeCell([("Ban", 0.0, 0.0, 0.0)])
    cfg = load_config(["perception=oracle", f"pipeline.grasp.top_fallback={mode}", "pipeline.grasp.top_continuation_m=0.004"])
    pipe = build_pipeline(cfg, cell, cell.layout)
    pipe.perception, pipe.tray_size_m = "learned", None  # as the learned pipeline, no tray walls
    depth, mask = _scene(0.0)
    pipe._grasps_on = lambda p, inst: [_grasp_along_the_length(inst.mask)]
    frame = Frame(np.zeros((*depth.shape, 3), np.uint8), depth.astype(np.float32), K, T)
    p = Perception(frame, frame.rgb, [Instance(mask, "Ban", 0.9)], None, [0])
    if source is None:
        with pytest.raises(NothingFound, match="along the jaw-closing line"):
            pipe.choose_target(p)
        return
    target, _ = pipe.choose_target(p)
    assert target.source == source and abs(target.grasp3d.width_m - 0.06) < 0.003


def test_a_bad_fallback_mode_is_a_config_error():
    from fake_cell import FakeCell

    from inference.run import build_pipeline, load_config

    cell = FakeCell([("Ban", 0.0, 0.0, 0.0)])
    with pytest.raises(ValueError, match="top_fallback"):
        build_pipeline(load_config(["pipeline.grasp.top_fallback=always"]), cell, cell.layout)


def _standing_cylinder(diameter=0.035, height=0.075):
    """Depth of an upright cylinder (round top) at the world origin, and its top's mask."""
    uu, vv = np.meshgrid(np.arange(640, dtype=float), np.arange(480, dtype=float))
    x, y = (uu - K[0, 2]) * (0.65 - height) / K[0, 0], -(vv - K[1, 2]) * (0.65 - height) / K[1, 1]
    top = np.hypot(x, y) <= diameter / 2
    return np.where(top, 0.65 - height, 0.65), top


@pytest.mark.parametrize("wall_turn", [False, True])
def test_a_candidate_into_the_tray_wall_is_turned_a_quarter(wall_turn):
    """A round top 8 mm from the +x wall: the net closes along x (a finger into the wall); with
    ``grasp.wall_turn`` the same centre closing along y (along the wall) is tried and taken."""
    from fake_cell import FakeCell

    from inference.camera import Frame
    from inference.grasp_pose import Grasp2D
    from inference.pipeline import NothingFound, Perception
    from inference.run import build_pipeline, load_config
    from inference.selection import Instance

    cell = FakeCell([("Yun", 0.0, 0.0, 0.0)])
    pipe = build_pipeline(load_config(["perception=oracle", f"pipeline.grasp.wall_turn={wall_turn}"]), cell,
                          cell.layout)  # fmt: skip
    pipe.perception, pipe.tray_size_m = "learned", (2 * (0.0175 + 0.008), 0.4)
    depth, mask = _standing_cylinder()
    ys, xs = np.nonzero(mask)
    pipe._grasps_on = lambda p, inst: [Grasp2D((float(xs.mean()), float(ys.mean())), 0.0, 30.0, 0.9)]
    frame = Frame(np.zeros((*depth.shape, 3), np.uint8), depth.astype(np.float32), K, T)
    p = Perception(frame, frame.rgb, [Instance(mask, "Yun", 0.9)], None, [0])
    if not wall_turn:
        with pytest.raises(NothingFound, match="tray wall"):
            pipe.choose_target(p)
        return
    target, _ = pipe.choose_target(p)
    assert target.source == "wall_turn" and abs(math.cos(target.grasp2d.angle_rad)) < 1e-9
    jaw_line = target.grasp3d.T_world_tcp[:3, 1]  # the fingers close along TCP y: now along the wall (world y)
    assert abs(jaw_line[1]) > 0.999 and abs(target.grasp3d.width_m - 0.035) < 0.01  # across the diameter
