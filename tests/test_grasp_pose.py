"""Pixel grasp -> 3-D grasp: projection round trip, yaw convention, jaw depth, bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest

from inference.grasp_pose import (
    Grasp2D,
    GraspPoseError,
    JawGeometry,
    grasp_to_world,
    pixel_to_world,
    tcp_rotation,
    world_to_pixel,
    wrap_half_turn,
)

K = np.array([[615.0, 0.0, 320.0], [0.0, 615.0, 240.0], [0.0, 0.0, 1.0]])


def _camera(tilt_deg=2.0, height=0.65):
    """Camera-to-world, OpenCV axes, looking down, slightly tilted."""
    a = math.radians(tilt_deg)
    R_down = np.diag([1.0, -1.0, -1.0])  # x right = world x, z forward = world -z
    Rx = np.array([[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]])
    T = np.eye(4)
    T[:3, :3] = R_down @ Rx
    T[:3, 3] = [0.01, -0.02, height]
    return T


def _plane_depth(T, z_world, shape=(480, 640)):
    """Depth (optical axis) of the horizontal plane z = z_world, per pixel."""
    h, w = shape
    uu, vv = np.meshgrid(np.arange(w, dtype=float), np.arange(h, dtype=float))
    rays = np.linalg.solve(K, np.stack([uu.ravel(), vv.ravel(), np.ones(h * w)]))  # camera frame, z = 1
    rw = T[:3, :3] @ rays
    t = (z_world - T[2, 3]) / rw[2]
    return t.reshape(h, w).astype(np.float64)


def test_pixel_world_round_trip_against_projection():
    T = _camera()
    P = np.array([0.05, 0.03, 0.02])
    uv = world_to_pixel(P, K, T)
    z = (np.linalg.inv(T) @ np.r_[P, 1.0])[2]
    np.testing.assert_allclose(pixel_to_world(uv[0], uv[1], z, K, T), P, atol=1e-12)
    # a grasp across a 40 mm wide object centred on P, jaw line at 30 deg in the world
    yaw = math.radians(30)
    c = np.array([math.cos(yaw), math.sin(yaw), 0.0]) * 0.02
    a, b = world_to_pixel(P - c, K, T), world_to_pixel(P + c, K, T)
    g = Grasp2D(tuple(uv), math.atan2(b[1] - a[1], b[0] - a[0]) % math.pi, float(np.linalg.norm(b - a)))
    depth = _plane_depth(T, P[2])
    g3 = grasp_to_world(g, depth, K, T, jaw=JawGeometry(max_insertion_m=0.0, tip_clearance_m=0.0))
    np.testing.assert_allclose(g3.surface_world, P, atol=2e-4)
    assert g3.width_m == pytest.approx(0.04, abs=5e-4)
    assert g3.opening_m == pytest.approx(0.05, abs=5e-4)  # width + 10 mm margin
    # yaw is the world angle of the jaw line, mod pi; TCP y axis along it, z down
    assert wrap_half_turn(g3.yaw_rad, yaw) == pytest.approx(yaw, abs=2e-2)
    R = g3.T_world_tcp[:3, :3]
    assert abs(R[:, 1] @ c / 0.02) == pytest.approx(1.0, abs=1e-3)
    np.testing.assert_allclose(R[:, 2], [0, 0, -1], atol=1e-12)


def test_yaw_is_wrapped_near_the_reference():
    for ref in (0.0, 2.5, -3.0, 6.0):
        y = wrap_half_turn(0.3, ref)
        assert abs(y - ref) <= math.pi / 2 + 1e-12
        assert (y - 0.3) / math.pi == pytest.approx(round((y - 0.3) / math.pi), abs=1e-12)
    np.testing.assert_allclose(tcp_rotation(0.0)[:, 1], [1, 0, 0])  # jaw line along world x at yaw 0


def test_fingers_go_down_to_just_above_what_is_under_them():
    """A 20 mm high block on a floor: the tips go 20 mm - clearance below its top, not into the floor."""
    T = _camera(tilt_deg=0.0)
    depth = _plane_depth(T, 0.0)  # floor
    block = _plane_depth(T, 0.02)
    uv = world_to_pixel(np.array([0.0, 0.0, 0.02]), K, T)
    u0, v0 = int(uv[0]), int(uv[1])
    depth[v0 - 15 : v0 + 16, u0 - 15 : u0 + 16] = block[
        v0 - 15 : v0 + 16, u0 - 15 : u0 + 16
    ]  # ~ 38 mm square
    g = Grasp2D(tuple(uv), 0.0, 30.0)
    jaw = JawGeometry()
    g3 = grasp_to_world(g, depth, K, T, jaw=jaw)
    assert g3.insertion_m == pytest.approx(0.02 - jaw.tip_clearance_m, abs=5e-4)
    tips_z = g3.position_world[2] - jaw.pad_height_m / 2
    assert tips_z == pytest.approx(jaw.tip_clearance_m, abs=5e-4)


def test_jaws_are_centred_on_the_mask_chord():
    T = _camera(tilt_deg=0.0)
    depth = _plane_depth(T, 0.02)
    mask = np.zeros(depth.shape, bool)
    mask[200:260, 300:340] = True  # 40 px wide along u
    g = Grasp2D((330.0, 230.0), 0.0, 40.0)  # 10 px right of the chord's middle
    g3 = grasp_to_world(g, depth, K, T, mask=mask)
    centre = pixel_to_world(319.5, 230.0, depth[230, 320], K, T)
    assert g3.surface_world[0] == pytest.approx(centre[0], abs=1e-3)
    assert g3.surface_world[1] == pytest.approx(centre[1], abs=1e-3)  # not moved along the object axis


def test_top_continuation_opens_the_jaws_around_a_top_the_mask_misses():
    """A 60 mm wide box top 30 mm above the floor whose mask covers only its right 40 mm (a plain face the
    segmenter missed): on the mask alone one finger lands on the box (no insertion); continuing the chord
    over the depth at the top's height centres the jaws on the whole top and both fingers go down."""
    T = _camera(tilt_deg=0.0)
    depth = _plane_depth(T, 0.0)
    top = _plane_depth(T, 0.03)
    lo, hi = world_to_pixel(np.array([-0.03, -0.02, 0.03]), K, T), world_to_pixel(np.array([0.03, 0.02, 0.03]), K, T)
    (u0, u1), (v0, v1) = sorted((lo[0], hi[0])), sorted((lo[1], hi[1]))
    u0, u1, v0, v1 = int(u0), int(u1) + 1, int(v0), int(v1) + 1
    depth[v0:v1, u0:u1] = top[v0:v1, u0:u1]
    mask = np.zeros(depth.shape, bool)
    cut = u0 + (u1 - u0) // 3  # the mask misses the left third
    mask[v0:v1, cut:u1] = True
    c = ((cut + u1) / 2, (v0 + v1) / 2)
    g = Grasp2D(c, 0.0, float(u1 - cut))
    plain = grasp_to_world(g, depth, K, T, mask=mask, margin_m=0.006)
    assert plain.insertion_m < 0.005  # a finger on the missed part of the top
    jaw = JawGeometry(top_continuation_m=0.004)
    g3 = grasp_to_world(g, depth, K, T, mask=mask, margin_m=0.006, jaw=jaw)
    assert g3.surface_world[0] == pytest.approx(0.0, abs=2e-3)  # centred on the whole 60 mm top
    assert g3.opening_m >= 0.06
    assert g3.insertion_m == pytest.approx(0.03 - jaw.tip_clearance_m, abs=1e-3)  # down to the floor
    # a neighbour at the same height touching the box: the chord spans both, beyond the stroke -> refused
    depth2 = depth.copy()
    far = world_to_pixel(np.array([-0.09, 0.0, 0.03]), K, T)
    depth2[v0:v1, int(far[0]) : u0] = top[v0:v1, int(far[0]) : u0]
    with pytest.raises(GraspPoseError, match="along the jaw-closing line"):
        grasp_to_world(g, depth2, K, T, mask=mask, margin_m=0.006, jaw=jaw)


def test_a_grasp_along_a_drug_longer_than_the_stroke_is_refused():
    """A 100 x 50 mm box top: closing across it is a pose, closing along its length is a clear error (the
    open jaws cannot fit around it), so the pipeline tries its next candidate."""
    T = _camera(tilt_deg=0.0)
    depth = _plane_depth(T, 0.02)
    lo, hi = world_to_pixel(np.array([-0.05, -0.025, 0.02]), K, T), world_to_pixel(np.array([0.05, 0.025, 0.02]), K, T)
    (u0, u1), (v0, v1) = sorted((lo[0], hi[0])), sorted((lo[1], hi[1]))
    mask = np.zeros(depth.shape, bool)
    mask[int(v0) : int(v1) + 1, int(u0) : int(u1) + 1] = True
    c = world_to_pixel(np.array([0.03, 0.0, 0.02]), K, T)  # near one end, as a grasp net's peak may be
    across = grasp_to_world(Grasp2D(tuple(c), math.pi / 2, 33.0), depth, K, T, mask=mask)
    assert across.width_m < 0.085
    with pytest.raises(GraspPoseError, match="along the jaw-closing line"):
        grasp_to_world(Grasp2D(tuple(c), 0.0, 33.0), depth, K, T, mask=mask)


@pytest.mark.parametrize(
    "case, match",
    [
        ("nan", "no valid depth"),
        ("off_image", "off the"),
        ("too_wide", "beyond the 85 mm stroke"),
        ("int_depth", "float array in metres"),
        ("off_mask", "not on the target mask"),
    ],
)
def test_bad_grasps_raise_a_clear_error(case, match):
    T = _camera()
    depth = _plane_depth(T, 0.0)
    g = Grasp2D((320.0, 240.0), 0.0, 40.0)
    mask = None
    if case == "nan":
        depth[:] = np.nan
    elif case == "off_image":
        g = Grasp2D((700.0, 240.0), 0.0, 40.0)
    elif case == "too_wide":
        g = Grasp2D((320.0, 240.0), 0.0, 100.0)  # ~ 106 mm at 0.65 m
    elif case == "int_depth":
        depth = (depth * 1000).astype(np.uint16)
    elif case == "off_mask":
        mask = np.zeros(depth.shape, bool)
        mask[:50, :50] = True
    with pytest.raises(GraspPoseError, match=match):
        grasp_to_world(g, depth, K, T, mask=mask)
