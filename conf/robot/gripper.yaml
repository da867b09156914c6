# The one parallel-jaw gripper (inference.sim.gripper.GripperParams): free-floating in the grasp trials,
# mounted on the UR5 flange in the cell. Contact/actuation values: REFERENCE.md "MuJoCo contact settings
# for reliable parallel-jaw grasps". TCP = pad centre, palm_size_m[2] + finger_length_m - pad_height_m/2
# (= 0.10 m) along the flange z axis.
stroke_m: 0.085               # max jaw gap
force_n: 40.0                 # grip force limit (actuator forcerange on the gap tendon)
kp: 1000.0                    # jaw servo on the gap tendon [N/m]
kv: 20.0
close_overdrive_m: 0.06       # close() commands gap = -this (kp * 0.06 = 60 N > force_n: force-limited)
pad_width_m: 0.02             # = sim_datagen grasps.jaw_size_m
pad_height_m: 0.02
pad_thickness_m: 0.003
finger_thickness_m: 0.01      # = sim_datagen grasps.finger_thickness_m
finger_length_m: 0.08
palm_size_m: [0.03, 0.05, 0.03]   # body; each finger's rack slides in it, reaching stroke/2 inward
palm_mass_kg: 0.4
finger_mass_kg: 0.05
pad_friction: [1.0, 0.005, 0.0001]
pad_condim: 4
pad_priority: 1
pad_solref: [0.004, 1.0]
pad_solimp: [0.95, 0.99, 0.001, 0.5, 2.0]
finger_damping: 1.0
# free-floating base servos (grasp trials only)
free_kp_lin: 20000.0
free_kv_lin: 300.0
free_kp_rot: 200.0
free_kv_rot: 4.0
free_armature: 0.01
