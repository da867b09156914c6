"""The one parallel-jaw gripper: stroke, force limit, frames, config."""

from __future__ import annotations

import numpy as np
import pytest

from datasets.errors import ConfigError
from inference.grasp_pose import tcp_rotation
from inference.sim.gripper import GripperParams, add_gripper, load_gripper_params
from sim_datagen.catalog import load_catalog
from sim_datagen.cell import Placement, build_cell_spec

import mujoco  # noqa: E402  isort: skip


def _free_cell(placements=()):
    spec = build_cell_spec(list(placements))
    handle = add_gripper(spec)
    model = spec.compile()
    data = mujoco.MjData(model)
    return model, data, handle.bind(model, data), handle


def _closed_on_a_box():
    """The free gripper closed across the 50 mm side of an Amo box (95 x 50 x 20 mm) lying on the tray floor:
    (model, data, io, body id of the box)."""
    amo = next(s for s in load_catalog() if s.short == "Amo")
    model, data, io, _ = _free_cell([Placement(amo, (0.0, 0.0, 0.0101))])
    T = np.eye(4)
    T[:3, :3] = tcp_rotation(np.pi / 2)  # jaws close along world y, across the 50 mm side
    T[:3, 3] = [0.0, 0.0, 0.01]
    io.place(T)
    io.set_opening_now(0.06)
    mujoco.mj_step(model, data, 50)
    io.close()
    mujoco.mj_step(model, data, 400)
    return model, data, io, mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "drug_1")


def test_max_opening_is_the_85mm_stroke_and_close_stops_at_zero():
    model, data, io, _ = _free_cell()
    io.command_opening(0.2)  # clipped to the stroke
    mujoco.mj_step(model, data, 300)
    assert io.opening() == pytest.approx(0.085, abs=5e-4)
    io.close()
    mujoco.mj_step(model, data, 300)
    assert -0.002 < io.opening() < 0.001  # the fingers stop at their limits, they do not pass each other


def test_grip_force_is_limited_to_40N_on_a_box():
    model, data, io, body = _closed_on_a_box()
    assert io.holds(body)
    assert io.jaw_force() == pytest.approx(-40.0, abs=1e-6)  # saturated: the force limit sets the grip
    pad = io.pad_ids[0]
    f6, normal = np.zeros(6), 0.0
    for i, c in enumerate(data.contact[: data.ncon]):
        if pad in (c.geom1, c.geom2):
            mujoco.mj_contactForce(model, data, i, f6)
            normal += f6[0]
    assert normal == pytest.approx(40.0, rel=0.05)
    assert io.opening() == pytest.approx(0.05, abs=1e-3)  # pads sink < 0.5 mm per side


def test_open_jaws_brushing_a_drug_with_both_pads_are_not_squeezing_it():
    # the cell's referee (SimCell.held_object) counts a drug as held only while the jaws squeeze: at the release
    # in the box, open pads can touch a drug already there on both sides
    model, data, io, body = _closed_on_a_box()
    assert io.holds(body) and io.squeezing()
    io.command_opening(io.opening() + 0.0005)  # opened to release, the pads still on both sides
    mujoco.mj_step(model, data, 20)
    assert not io.squeezing()
    io.command_opening(0.085)
    mujoco.mj_step(model, data, 300)
    assert not io.squeezing() and not io.holds(body)


def test_mounted_tcp_is_the_tool_offset_along_parent_z():
    spec = build_cell_spec([])
    flange = spec.worldbody.add_body(name="flange", pos=[0.1, -0.2, 0.5], quat=[0.0, 1.0, 0.0, 0.0])
    handle = add_gripper(spec, parent=flange, pos=(0.0, 0.0, 0.0))
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    io = handle.bind(model, data)
    T = io.tcp_pose()
    off = handle.params.tcp_offset_m
    np.testing.assert_allclose(T[:3, 3], [0.1, -0.2, 0.5 - off], atol=1e-9)  # flange z points down here
    np.testing.assert_allclose(T[:3, 2], [0.0, 0.0, -1.0], atol=1e-9)
    assert model.nu == 1 and not handle.free  # only the jaw actuator: the arm carries the gripper
    with pytest.raises(RuntimeError, match="mounted"):
        io.place(np.eye(4))


def test_free_gripper_reaches_a_commanded_tcp_pose():
    model, data, io, _ = _free_cell()
    T = np.eye(4)
    T[:3, :3] = tcp_rotation(0.7)
    T[:3, 3] = [0.05, 0.02, 0.2]
    io.set_tcp_target(T)
    mujoco.mj_step(model, data, 500)
    np.testing.assert_allclose(io.tcp_pose(), T, atol=1e-3)


def test_config_file_matches_defaults_and_rejects_unknown_keys(tmp_path):
    assert load_gripper_params() == GripperParams()
    bad = tmp_path / "g.yaml"
    bad.write_text("stroke_m: 0.085\nforce: 40\n")
    with pytest.raises(ConfigError, match="force"):
        load_gripper_params(bad)
    with pytest.raises(ConfigError, match="close_overdrive_m"):
        GripperParams.from_dict({"close_overdrive_m": 0.01})  # 1000 N/m x 0.01 m < 40 N: not force-limited
