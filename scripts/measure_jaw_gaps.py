"""The closed jaws' gap on each drug class, in the simulated cell: what ``pipeline.grasp.jaw_pad_press_m`` is.

For each class and seed, one drug alone on the tray; the first collision-free on-top ground-truth grasp is
executed (open, above, descend, close) and the pads' gap once closed is printed beside the grasp's width.
Measured (the four cylinders, seeds 0-2, every trial identical): 24.04 / 29.22 / 34.37 / 39.46 mm for
25 / 30 / 35 / 40 mm, i.e. the pads press 0.6-0.8 mm in.

    MUJOCO_GL=egl python scripts/measure_jaw_gaps.py Niu VE Yun Ory [--seeds 3]
"""

from __future__ import annotations

import argparse
import os

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402

from inference.grasp_pose import Grasp2D, GraspPoseError, grasp_to_world  # noqa: E402
from inference.kinematics import choose_nearest, rot_z  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("classes", nargs="+", help="catalog short names, e.g. Niu VE")
    ap.add_argument("--seeds", type=int, default=3)
    args = ap.parse_args()
    from inference.sim.cell import SimCell

    cell = SimCell.from_config({"cell": {"randomize_look": False, "depth_noise": False}})
    kin = cell.layout.kinematics()

    def ik(T, ref):
        flip = np.eye(4)
        flip[:3, :3] = rot_z(np.pi)
        return choose_nearest(np.concatenate([kin.inverse(T), kin.inverse(T @ flip)]), ref, -2 * np.pi, 2 * np.pi)

    print("class seed  width_px  gap_mm  held")
    for cls in args.classes:
        for seed in range(args.seeds):
            cell.reset(10 + seed, classes=[cls])
            (inst,) = cell.ground_truth()
            frame = cell.camera.capture()
            grasps = [g for g in inst["grasps"] if g["collision_free"] and g["on_top"]]
            if not grasps:
                print(f"{cls:5s} {seed:4d}  no collision-free grasp")
                continue
            try:
                g3 = grasp_to_world(Grasp2D.from_meta(grasps[0]), frame.depth_m, frame.K, frame.T_world_cam, inst["mask"])
            except GraspPoseError as err:
                print(f"{cls:5s} {seed:4d}  {err}")
                continue
            robot = cell.robot
            q_above = ik(cell.layout.T_base_world @ g3.pregrasp(0.10), robot.state().q)
            q_grasp = ik(cell.layout.T_base_world @ g3.T_world_tcp, q_above)
            robot.open_gripper(g3.opening_m)
            moved = all(robot.move_joints(q).ok for q in (q_above, q_grasp))
            gap = robot.close_gripper()
            held = cell.held_object() == inst["group_id"]
            note = "" if moved else "  (a move failed)"
            print(f"{cls:5s} {seed:4d}  {grasps[0]['width_px']:8.1f}  {gap * 1000:6.2f}  {held}{note}")
    cell.close()


if __name__ == "__main__":
    main()
