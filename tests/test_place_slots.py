"""inference.motion: the order of the release points in the dispensing box (``pipeline.motion.slot_order``)."""

import numpy as np
import pytest

from datasets.errors import ConfigError
from inference.kinematics import UR5
from inference.motion import PLACE_SLOT_ORDERS, MotionParams, MotionPlanner
from inference.planner.exact import ExactOptimum
from inference.planner.limits import Limits
from inference.planner.planner import Planner


def _motion(order: str, box_xy) -> MotionPlanner:
    kin = UR5.with_tool_offset([0.0, 0.0, 0.10])
    planner = Planner(ExactOptimum(), Limits.ur5(tcp_speed=0.25), kin)
    T_base = np.eye(4)
    T_base[:3, 3] = [0.0, -0.45, 0.0]
    return MotionPlanner(planner, kin, T_base, [*box_xy, 0.0], box_rim_z=0.05,
                         params=MotionParams.from_config({"slot_order": order}))  # fmt: skip


def _releases(m: MotionPlanner) -> np.ndarray:
    grasp = np.eye(4)
    grasp[:3, :3] = np.diag([1.0, -1.0, -1.0])  # top-down
    grasp[:3, 3] = [0.05, 0.02, 0.02]
    return np.array([m.place_pose_world(grasp, 0.03, k)[:2, 3] for k in range(len(PLACE_SLOT_ORDERS["corners"]))])


@pytest.mark.parametrize("box_xy", [(-0.39, 0.0), (0.0, 0.45)])
def test_near_first_fills_the_row_facing_the_tray_first_and_the_far_row_last(box_xy):
    m = _motion("near_first", box_xy)
    toward_tray = -np.asarray(box_xy) / np.linalg.norm(box_xy)
    depth = (_releases(m) - np.asarray(box_xy)) @ toward_tray  # + on the tray's side of the box centre
    assert np.allclose(depth[:3], 0.06) and np.allclose(depth[3:6], 0.0) and np.allclose(depth[6:], -0.06)


def test_both_orders_use_the_same_nine_release_points():
    a = _releases(_motion("corners", (-0.39, 0.0)))
    b = _releases(_motion("near_first", (-0.39, 0.0)))
    key = lambda p: sorted(map(tuple, np.round(p, 6)))  # noqa: E731
    assert key(a) == key(b) and len(set(key(a))) == 9
    assert np.allclose(a[0], [-0.45, -0.06])  # corners: the far corner first (the order measured before)


def test_an_unknown_slot_order_names_the_key_and_the_known_ones():
    with pytest.raises(ConfigError, match=r"slot_order.*'spiral'.*corners.*near_first"):
        MotionParams.from_config({"slot_order": "spiral"})


def test_downstream_last_sorts_the_release_points_along_the_swing_into_the_box():
    """The arm swings about its base (world (0, -0.45)); a transfer from the tray enters the box at (-0.39, 0)
    along that circle's tangent, toward -x and -y. The release points are used upstream first."""
    m = _motion("downstream_last", (-0.39, 0.0))
    d = m.arrival_direction()
    assert d[0] < 0 and d[1] < 0 and np.linalg.norm(d) == pytest.approx(1.0)
    assert np.dot(d, np.array([-0.39, 0.45])) == pytest.approx(0.0, abs=1e-9)  # tangent: normal to base -> box
    along = (_releases(m) - np.array([-0.39, 0.0])) @ d
    assert np.all(np.diff(along) >= -1e-9) and along[0] < 0 < along[-1]
    assert np.allclose(_releases(m)[-1], [-0.45, -0.06])  # the most downstream corner last
    mirrored = _motion("downstream_last", (0.39, 0.0)).arrival_direction()  # box on the other side of the tray
    assert mirrored[0] > 0 and mirrored[1] < 0
