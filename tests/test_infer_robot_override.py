"""A `+robot.…` override of conf/robot/ur5.yaml reaches the cell and the pipeline's planner alike (one layout)."""

from inference.run import build, load_config


def test_a_robot_override_reaches_the_cell_and_the_planner(tmp_path):
    cfg = load_config(["+robot.box.wall_height_m=0.07", f"out={tmp_path}"])
    cell, pipe, layout = build(cfg)
    assert layout is cell.layout
    assert layout.box.wall_height_m == 0.07
    assert load_config([f"out={tmp_path}"]).get("robot") is None  # the default: conf/robot/ur5.yaml as it is
    assert build(load_config([f"out={tmp_path}"]))[2].box.wall_height_m == 0.05
