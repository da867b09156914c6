"""A kinematic stand-in for ``inference.sim.cell.SimCell`` (tests of the loop's logic in milliseconds).

Boxes lie flat on the tray floor; the camera looks straight down; the robot follows any trajectory exactly
(the real UR5 FK gives the TCP); closing the jaws holds the drug whose centre is within 2 cm of the TCP; opening
drops it straight down: into the box if it is above the box, else onto the tray. ``lie`` relabels drugs in
the perception only (the referee's ``instance_classes`` keeps the truth) to test the class check.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from inference.camera import Frame
from inference.cell_layout import load_layout
from inference.robot import ExecutionResult, RobotState
from sim_datagen.catalog import load_catalog

F, CAM_Z = 615.0, 0.65
K = np.array([[F, 0, 320.0], [0, F, 240.0], [0, 0, 1.0]])
T_WORLD_CAM = np.eye(4)
T_WORLD_CAM[:3, :3] = np.diag([1.0, -1.0, -1.0])
T_WORLD_CAM[2, 3] = CAM_Z


class FakeCell:
    def __init__(self, drugs, lie=None, misses=0, true_gaps=False):
        """drugs: [(class short, x, y, yaw)] lying flat; lie: {group_id: class shown to the perception};
        misses: the first ``misses`` closes find nothing between the fingers; true_gaps: the closed jaws stop at
        the held drug's middle size less 0.7 mm (as the MuJoCo pads do), else at 50 mm."""
        self.misses, self.true_gaps = int(misses), bool(true_gaps)
        self.closes: list[np.ndarray] = []  # TCP position at each close
        self.layout = load_layout()
        self.kin = self.layout.kinematics()
        self.specs = {s.short: s for s in load_catalog()}
        self.drugs0, self.lie = drugs, lie or {}
        self.camera, self.robot, self.T_world_base = self, self, self.layout.T_world_base
        self.reset(0)

    # -- cell ---------------------------------------------------------------------------------------
    def reset(self, seed, n_drugs=10, classes=None):
        self.objs = {}
        for k, (c, x, y, yaw) in enumerate(self.drugs0, start=1):
            h = sorted(self.specs[c].size_mm)[0] / 1000
            self.objs[k] = {"class": c, "pos": np.array([x, y, h / 2]), "yaw": yaw, "where": "tray", "h": h}
        self.q = self.layout.home.copy()
        self.held, self.sim_time_s, self.opening = None, 0.0, 0.085

    def instance_classes(self):
        return {k: o["class"] for k, o in self.objs.items()}

    @property
    def placements(self):  # SimCell's: one per drug, in group_id order, with the catalog spec
        return [SimpleNamespace(spec=self.specs[o["class"]]) for o in self.objs.values()]

    def drug_positions(self):
        return np.array([o["pos"] for o in self.objs.values()])

    def objects_in_tray(self):
        return [k for k, o in self.objs.items() if o["where"] == "tray"]

    def objects_in_box(self):
        return [k for k, o in self.objs.items() if o["where"] == "box"]

    def held_object(self):
        return self.held

    def _tcp_world(self):
        return self.T_world_base @ self.kin.forward(self.q)

    def _footprint(self, o):
        s = self.specs[o["class"]]
        a, b = sorted(s.size_mm, reverse=True)[:2]
        z = CAM_Z - o["pos"][2] - o["h"] / 2
        u, v = 320 + F * o["pos"][0] / z, 240 - F * o["pos"][1] / z
        ys, xs = np.mgrid[0:480, 0:640]
        c, sn = np.cos(o["yaw"]), np.sin(o["yaw"])
        du, dv = xs - u, -(ys - v)
        along, across = du * c + dv * sn, -du * sn + dv * c
        m = (np.abs(along) <= a / 2000 * F / z) & (np.abs(across) <= b / 2000 * F / z)
        return m, z, (u, v), b / 1000 * F / z

    def ground_truth(self):
        out = []
        for k, o in self.objs.items():
            if o["where"] != "tray":
                continue
            m, z, (u, v), width_px = self._footprint(o)
            angle = (-o["yaw"] - np.pi / 2) % np.pi  # the jaws close across the box (image v points down)
            g = {"center_px": [u, v], "angle_rad": angle, "width_px": width_px, "jaw_size_px": 20.0,
                 "collision_free": True, "on_top": True}
            out.append({"group_id": k, "class": self.lie.get(k, o["class"]), "mask": m, "completeness": 1.0,
                        "on_top": True, "grasps": [g], "body_id": k})
        return out

    # -- camera -------------------------------------------------------------------------------------
    def capture(self):
        rgb = np.full((480, 640, 3), 200, np.uint8)
        depth = np.full((480, 640), CAM_Z, np.float32)
        for o in self.objs.values():
            if o["where"] == "tray":
                m, z, _, _ = self._footprint(o)
                rgb[m], depth[m] = (30, 110, 190), z
        return Frame(rgb, depth, K.copy(), T_WORLD_CAM.copy(), self.sim_time_s)

    # -- robot --------------------------------------------------------------------------------------
    def state(self):
        return RobotState(self.q.copy(), np.zeros(6), self.opening, self.kin.forward(self.q), self.sim_time_s)

    def execute(self, traj, stop_error_m=None):
        q0 = traj.sample(np.array([0.0]))[0][0]
        if np.abs(q0 - self.q).max() > 1e-6:
            return ExecutionResult(False, "trajectory does not start at the current q")
        self.q = traj.sample(np.array([traj.duration]))[0][0]
        self.sim_time_s += traj.duration
        if self.held is not None:
            self.objs[self.held]["pos"] = self._tcp_world()[:3, 3].copy()
        return ExecutionResult(True, sim_time_s=traj.duration)

    def move_joints(self, q_goal, duration_s=None):
        self.q = np.asarray(q_goal, float).copy()
        self.sim_time_s += duration_s or 2.0
        return ExecutionResult(True)

    def open_gripper(self, width_m=None):
        self.opening = 0.085 if width_m is None else width_m
        if self.held is not None:
            o = self.objs[self.held]
            inside = self.layout.box.contains(np.r_[o["pos"][:2], 0.01])
            o["where"] = "box" if inside else "tray"
            o["pos"][2] = o["h"] / 2
            self.held = None
        self.sim_time_s += 0.2

    def close_gripper(self):
        tcp = self._tcp_world()[:3, 3]
        self.closes.append(tcp.copy())
        for k, o in self.objs.items():
            if len(self.closes) <= self.misses:
                break
            if o["where"] == "tray" and np.hypot(*(o["pos"][:2] - tcp[:2])) < 0.02 and tcp[2] < o["pos"][2] + o["h"]:
                self.held = k
        self.sim_time_s += 0.3
        self.opening = 0.05 if self.held else 0.0
        if self.held and self.true_gaps:
            self.opening = sorted(self.specs[self.objs[self.held]["class"]].size_mm)[1] / 1000 - 0.0007
        return self.opening
