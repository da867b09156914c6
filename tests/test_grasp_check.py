"""The depth check of grasp candidates (inference.grasp_check) on hand-made depth, and its use in report=grasp."""

import math

import numpy as np
import pytest

from inference.grasp_check import (
    FingerCheck,
    chord_px,
    finger_block,
    finger_clearance,
    order_by_finger_clearance,
    slide_to_centre,
    slides,
)
from inference.grasp_pose import Grasp2D

K = np.array([[615.0, 0, 100], [0, 615.0, 100], [0, 0, 1]])  # ~1 px per mm at 0.62 m


def scene(neighbour_depth: float | None):
    """A 40 x 120 px box (top at 0.62 m) on a floor at 0.65 m; a neighbour block just right of its upper
    half, 2 px past the box edge (inside the finger footprint) at ``neighbour_depth``."""
    depth = np.full((200, 200), 0.65, np.float32)
    mask = np.zeros((200, 200), bool)
    mask[40:160, 80:120] = True
    depth[mask] = 0.62
    if neighbour_depth is not None:
        depth[40:90, 122:140] = neighbour_depth
    return mask, depth


def grasp(v: float, u: float = 100.0, width: float = 36.0) -> Grasp2D:
    return Grasp2D((u, v), 0.0, width, 0.5, 20.0)  # closing along x, across the box


def test_chord_runs_to_the_mask_edges_both_ways():
    mask, _ = scene(None)
    assert chord_px(mask, (95, 100), np.array([1.0, 0.0])) == (15.0, 24.0)  # x 80 .. 119


def test_a_neighbour_above_the_finger_tips_blocks_and_one_below_them_does_not():
    mask, depth = scene(0.60)  # 20 mm above the box top: above the tips (12 mm below the top)
    why = finger_block(grasp(60), mask, depth, K)
    assert "the other finger" in why and "20 mm above the grasp point" in why
    assert finger_block(grasp(130), mask, depth, K) == ""  # the lower half: nothing beside it
    low, low_depth = scene(0.635)  # 15 mm below the box top: under the finger tips
    assert finger_block(grasp(60), low, low_depth, K) == ""


def test_one_pixel_of_a_neighbour_in_a_footprint_blocks_but_no_reading_does_not():
    mask, depth = scene(None)
    depth[60, 128] = 0.60  # one pixel, as the labels count it
    assert finger_block(grasp(60), mask, depth, K) != ""
    depth[55:66, 122:140] = np.nan  # the camera saw nothing there: no evidence of an obstacle
    assert finger_block(grasp(60), mask, depth, K) == ""


def test_the_jaws_sit_on_the_mask_chord_not_on_the_networks_width():
    """A grasp centred 10 px off the box's middle, with a narrow predicted width: the footprints still land
    beside the box (on the neighbour), as the labels' analytic grasp puts them."""
    mask, depth = scene(0.60)
    assert finger_block(grasp(60, u=90, width=20), mask, depth, K) != ""


def test_own_pixels_and_off_image_or_off_mask_candidates():
    mask, depth = scene(None)
    tab, tall = mask.copy(), depth.copy()
    tab[104:110, 120:132] = True  # a raised tab of the target itself beside the chord, under a footprint
    tall[104:110, 120:132] = 0.58
    assert finger_block(grasp(100), tab, tall, K) == ""  # its own pixels are no obstacle
    assert finger_block(grasp(100), mask, tall, K) != ""  # the same heights as a neighbour's block
    assert "off the 200x200 image" in finger_block(grasp(100, u=250), mask, depth, K)
    assert "not on the target mask" in finger_block(Grasp2D((20.0, 20.0), 0.0, 30, 0.5, 20), mask, depth, K)
    edge = np.zeros_like(mask)
    edge[40:160, 0:30] = True
    d2 = np.where(edge, 0.62, 0.65).astype(np.float32)
    assert "off the image" in finger_block(grasp(100, u=10, width=30), edge, d2, K)


def test_free_candidates_go_first_in_score_order_and_all_blocked_keeps_the_order():
    mask, depth = scene(0.60)
    cands = [grasp(50), grasp(70), grasp(120), grasp(140)]
    ordered, why = order_by_finger_clearance(cands, mask, depth, K)
    assert [g.center_px[1] for g in ordered] == [120, 140, 50, 70]
    assert why[:2] == ["", ""] and all(why[2:])
    blocked = [grasp(50), grasp(70)]
    assert order_by_finger_clearance(blocked, mask, depth, K)[0] == blocked


def test_min_room_puts_the_roomy_free_candidates_first():
    """``min_room_m``: a free candidate beside a neighbour just below the finger tips goes after a free one over
    the floor; off (0), the network's order among the free ones is kept."""
    mask, depth = scene(0.636)  # the neighbour's top 16 mm below the box top: below the 12 mm tips, 4 mm of room
    near, far = grasp(60), grasp(130)
    rooms = [finger_clearance(g, mask, depth, K)[0] for g in (near, far)]
    assert 0 < rooms[0] < 0.005 < rooms[1]
    assert order_by_finger_clearance([near, far], mask, depth, K)[0] == [near, far]
    assert order_by_finger_clearance([near, far], mask, depth, K, FingerCheck(min_room_m=0.005))[0] == [far, near]


def test_all_blocked_the_one_with_most_room_goes_first_unless_score_order_is_asked():
    mask, depth = scene(0.60)
    depth[40:60, 122:140] = 0.58  # the neighbour's upper part is taller still
    cands = [grasp(50), grasp(70)]
    no_slide = FingerCheck(slide_px=())
    room = [finger_clearance(g, mask, depth, K, no_slide)[0] for g in cands]
    assert room[0] < room[1] < 0  # 20 mm (+ 12 mm tips) above vs 40 mm: both blocked, the second less so
    ordered, why = order_by_finger_clearance(cands, mask, depth, K, no_slide)
    assert ordered == cands[::-1] and all(why)
    assert order_by_finger_clearance(cands, mask, depth, K, FingerCheck(slide_px=(), blocked_order="score"))[0] == cands
    assert finger_clearance(grasp(130), mask, depth, K)[0] > 0  # free: the floor, 30 mm below the top
    assert finger_clearance(grasp(100, u=250), mask, depth, K)[0] == -math.inf


def test_a_blocked_candidate_slides_along_its_jaws_to_the_free_part_of_the_target():
    mask, depth = scene(None)
    depth[40:80, 122:140] = 0.60  # a neighbour beside the box's upper third only
    g = grasp(80)
    assert finger_block(g, mask, depth, K) != ""
    moved = [m.center_px[1] for m in slides(g, mask, (4, 8, 12))]
    assert moved == [84, 76, 88, 72, 92, 68]  # nearest first, both ways
    assert [m.center_px[1] for m in slides(grasp(150), mask, (4, 8, 12))] == [154, 146, 158, 142, 138]  # on the mask
    ordered, why = order_by_finger_clearance([g], mask, depth, K, FingerCheck(slide_px=(4, 8, 12)))
    assert ordered[0].center_px == (100.0, 92.0) and why[0] == "" and ordered[1:] == [g]
    assert (ordered[0].angle_rad, ordered[0].score) == (g.angle_rad, g.score)
    assert order_by_finger_clearance([g], mask, depth, K, FingerCheck(slide_px=()))[0] == [g]


def test_depth_check_config_names_a_wrong_order():
    from datasets.errors import ConfigError

    assert FingerCheck.from_config({"enabled": True, "slide_px": [2, 6]}).slide_px == (2, 6)
    with pytest.raises(ConfigError, match="blocked_order"):
        FingerCheck.from_config({"enabled": True, "blocked_order": "random"})


class FakeDetector:
    """detect_on_target stands in for the network: two candidates on each target, the first ``first``."""

    decode_cfg = {"threshold": 0.1}
    use_depth = False  # an RGB model (GraspDetector.use_depth): report=grasp passes it no depth

    def __init__(self):
        self.calls = []

    def detect_on_target(self, rgb, mask, depth=None, top_k=1, decode_overrides=None):
        assert depth is None
        self.calls.append((top_k, decode_overrides))
        ys, xs = np.nonzero(mask)
        c = (float(xs.mean()), float(ys.mean()))
        return [Grasp2D((c[0] + 30, c[1]), 0.3, 20.0, 0.9, 8.0), Grasp2D(c, 0.0, 20.0, 0.5, 8.0)]


def test_report_records_the_checked_pick_and_the_networks_own_top1(tmp_path):
    import json

    from datasets.grasp_data import read_depth_m
    from evaluation.reports.grasp import iter_scenes, score_targets
    from tests.grasp_scenes import make_grasp_scenes

    root = make_grasp_scenes(tmp_path / "set", n=3)
    det = FakeDetector()
    check = FingerCheck(top_k=7, min_distance=4, threshold=0.05)
    recs = score_targets(det, root, "train", None, check=check)
    assert det.calls and all(c == (7, {"min_distance": 4, "threshold": 0.05}) for c in det.calls)
    by_target = {(st.scene_dir.name, t.group_id): (st, t) for st in iter_scenes(root, "train") for t in st.targets}
    for r in recs:
        st, t = by_target[(r["scene_dir"].split("/")[-1], r["group_id"])]
        K_s = np.asarray(json.loads((st.scene_dir / "meta.json").read_text())["camera"]["K"])
        depth = read_depth_m(st.scene_dir / "depth.png", st.rgb.shape[:2])
        ordered, _ = order_by_finger_clearance(det.detect_on_target(st.rgb, t.mask), t.mask, depth, K_s, check)
        assert r["grasp"]["center_px"] == list(ordered[0].center_px)
        assert r["depth_check"]["n_candidates"] == 2
        assert ("net_top1_rect_correct" in r) == ("any_candidate_rect_correct" in r) == bool(t.positives)
        if t.positives:
            assert r["any_candidate_rect_correct"] >= r["net_top1_rect_correct"]
            assert r["any_candidate_rect_correct"] >= r["rect_correct"]
    plain = score_targets(FakeDetector(), root, "train", None)
    assert all("depth_check" not in r for r in plain)


@pytest.mark.parametrize("angle", [0.0, math.pi / 2])
def test_the_check_turns_with_the_closing_line(angle):
    """The same scene and grasp turned by 90 deg (image transposed): the same verdicts."""
    mask, depth = scene(0.60)
    if angle:
        mask, depth = mask.T.copy(), depth.T.copy()
    g = grasp(60)
    g = Grasp2D(g.center_px[::-1], angle, g.width_px, g.score, g.jaw_size_px) if angle else g
    assert finger_block(g, mask, depth, K) != ""


def test_the_pipeline_tries_free_candidates_first_and_draws_the_wider_top_k():
    """pipeline.grasp.depth_check: the detector is asked for the check's top-k, the free candidates come first,
    and at most grasp.top_k are tried; off, the network's order and top_k stand."""
    from types import SimpleNamespace

    from inference.pipeline import Pipeline

    mask, depth = scene(0.60)

    class Det:
        def detect_on_target(self, image, m, depth=None, top_k=1, decode_overrides=None):
            self.asked = (top_k, decode_overrides)
            return [grasp(50), grasp(70), grasp(120), grasp(140)][:top_k]

    p = SimpleNamespace(frame=SimpleNamespace(depth_m=depth, K=K), image=np.zeros((200, 200, 3), np.uint8))
    inst = SimpleNamespace(mask=mask)
    on = SimpleNamespace(perception="learned", top_k=3, sr_where="off", detector=Det(), centre_slide=False,
                         finger_check=FingerCheck(top_k=10, min_distance=5, threshold=0.05))  # fmt: skip
    on._detected = lambda p_, i_: Pipeline._detected(on, p_, i_)
    got = Pipeline._grasps_on(on, p, inst)
    assert on.detector.asked == (10, {"min_distance": 5, "threshold": 0.05})
    assert [g.center_px[1] for g in got] == [120, 140, 50]
    off = SimpleNamespace(perception="learned", top_k=3, sr_where="off", detector=Det(), finger_check=None,
                          centre_slide=False)
    off._detected = lambda p_, i_: Pipeline._detected(off, p_, i_)
    assert [g.center_px[1] for g in Pipeline._grasps_on(off, p, inst)] == [50, 70, 120]
    assert off.detector.asked == (3, None)


def test_the_config_block_sets_any_field_and_names_an_unknown_key():
    from datasets.errors import ConfigError

    assert FingerCheck.from_config({"enabled": False, "top_k": 3}) is None
    chk = FingerCheck.from_config({"enabled": True, "top_k": 7, "finger_thickness_m": 0.0125})
    assert (chk.top_k, chk.finger_thickness_m, chk.jaw_size_m) == (7, 0.0125, 0.02)
    with pytest.raises(ConfigError, match="topk"):
        FingerCheck.from_config({"enabled": True, "topk": 7})



def test_the_best_candidate_slid_to_the_bodys_centre_is_tried_first_where_its_fingers_are_free():
    """pipeline.grasp.centre_slide: the network's best candidate, moved along its jaws to the mask's centre
    (v 99.5 on the box of ``scene``), goes first and the network's own follow; not where a neighbour stands in a
    finger footprint there, not for a candidate already at the centre, not with the option off or the oracle."""
    from types import SimpleNamespace

    from inference.pipeline import Pipeline

    g = slide_to_centre(grasp(50), scene(None)[0])
    assert np.allclose(g.center_px, (100.0, 99.5)) and (g.angle_rad, g.width_px) == (0.0, 36.0)
    assert slide_to_centre(grasp(98), scene(None)[0]) is None  # already within 4 px of the centre
    cands = [grasp(50), grasp(140)]

    def tried(neighbour=False, slide=True, perception="learned"):
        mask, depth = scene(None)
        if neighbour:
            depth[90:110, 122:140] = 0.60  # a taller neighbour 2 px right of the box, beside its centre
        p = SimpleNamespace(frame=SimpleNamespace(depth_m=depth, K=K), image=np.zeros((200, 200, 3), np.uint8))
        pipe = SimpleNamespace(perception=perception, finger_check=None, centre_slide=slide)
        pipe._detected = lambda p_, i_: list(cands)  # the network's (or the oracle's) candidates, in its order
        return [g.center_px[1] for g in Pipeline._grasps_on(pipe, p, SimpleNamespace(mask=mask))]

    assert tried() == [99.5, 50, 140]
    assert tried(neighbour=True) == [50, 140]  # a finger at v 99.5 would land on the neighbour
    assert tried(slide=False) == [50, 140]
    assert tried(perception="oracle") == [50, 140]
