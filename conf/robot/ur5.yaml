# The UR5 (CB3) cell: the SINGLE source of the frame convention, read by the simulated cell
# (inference.sim), the planner study's problems (inference.planner.problems) and the pipeline.
#
# World frame (sim_datagen.cell): z up, origin at the centre of the tray floor's top surface; the table top is
# at z = -tray_floor_thickness_m (-0.01). The camera looks down from 0.65 m above the origin.
# With the defaults below the tray centre is (0.45, 0, 0) and the box centre (0.45, 0.39, 0) in the BASE frame.
base:
  position_world: [0.0, -0.45, 0.0]   # base frame origin (centre of the base's mounting face) in the world
  yaw_deg: 90.0                       # base x = world +y: the tray lies in front of the robot (base +x)
  mount_plate: true                   # a plate under the base, from the table top up to the base (1 cm)

# flange -> TCP, in the flange frame (metres). The TCP of the mounted gripper (inference.sim.gripper, E):
# palm 0.03 + finger 0.08 - pad 0.02 / 2 = 0.10 m along flange z. The cell checks that the gripper's TCP
# site sits exactly here.
tool_offset: [0.0, 0.0, 0.10]

# The dispensing box (world frame): floor on the table, open top, right beside the tray's short side (world
# -x, base +y), as a real UR5 cell has it: its outer wall 12 mm from the tray's outer wall (-0.24 m), its centre
# 0.39 m from the tray centre. It was at (-0.45, -0.45) (0.64 m away; 8.2 s a transfer under the 250 mm/s
# TCP cap): with it beside the tray a pick's motions take about 40 % less (outputs/cycle, issue 10). Every
# place slot is reachable top-down, the arm above it stays out of the camera's view of the tray (the box's far
# half is at the image edge: the learned pipeline drops instances outside the tray), and the planner study's
# problems (inference.planner.problems) read the same centre.
box:
  centre_world: [-0.39, 0.0, 0.0]     # centre of the inner floor's top surface
  yaw_deg: 0.0
  inner_size_m: [0.26, 0.26]
  wall_height_m: 0.05                 # above the inner floor (was 0.07: a lower rim, a lower set-down)
  wall_thickness_m: 0.008
  floor_thickness_m: 0.01             # = tray floor: the inner floor's top is at world z = 0
  rgb: [0.2, 0.45, 0.75]

# Rest / capture posture (degrees, DH angles of inference.kinematics.UR5): tool down over the box side,
# the whole arm outside the camera's view (tests/test_sim_cell.py renders it), between tray and box.
home_deg: [230.0, -115.0, 110.0, -85.0, -90.0, 0.0]

# Pick-and-place heights above the tray / box floor (metres): the planner study's problems use them.
approach_height_m: 0.15               # lift-off / set-down above the grasp / release point
place_height_m: 0.06                  # TCP height above the box floor at release (drop-in; was 0.08)

# The arm in MuJoCo (inference.sim.ur5): joint limits, drive, and the tracking controller.
joints:
  position_limit_deg: 360.0           # +-360 deg on every joint (REFERENCE.md)
  torque_limit_nm: [150.0, 150.0, 150.0, 28.0, 28.0, 28.0]   # UR5 CB3 joint sizes 3,3,3,1,1,1
  armature: [0.10, 0.10, 0.10, 0.02, 0.02, 0.02]   # reflected rotor inertia [kg m^2]
  damping: [1.0, 1.0, 1.0, 0.2, 0.2, 0.2]          # viscous joint friction [N m s/rad]

controller:                            # inference.sim.controller.JointTracker, every physics step (500 Hz)
  # computed torque: tau = M(q) (qdd_ref + kp e + kd e_dot) + qfrc_bias (gravity + Coriolis) + damping qd_ref
  natural_frequency_hz: 10.0          # closed-loop error dynamics omega = 2 pi f: kp = omega^2, kd = 2 zeta omega
  damping_ratio: 1.0
  settle_s: 0.05                      # after a trajectory: hold the end point this long (was 0.15; errors < 1 mm)
  max_tracking_error_m: 0.02          # TCP error beyond this aborts a motion (a fault, like a UR protective stop)
  jaw_still_m_s: 0.005                # the gripper's close is done when the jaw gap moves slower than this (10 checks
                                      # of 5 steps in a row; a real gripper's "object detected"): a drug closed on
                                      # off its axis stalls the jaws, then turns in between them during the lift
                                      # (was 0.001: the close waited out that creep, up to the timeout) ...
  jaw_timeout_s: 1.0                  # ... or after this long

collision:
  include_gripper: true               # gripper geoms (palm, fingers, pads) touching tray/box/table also count
  stop_on_collision: true             # hold the arm where it is and report (UR protective stop)
