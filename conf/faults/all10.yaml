# The reliability run: every fault at 10 % (python -m inference faults=all10 episodes=200).
ik: 0.1
plan: 0.1
slip: 0.1
depth: 0.1
model_empty: 0.1
collision: 0.1
collision_depth_m: 0.03       # the injected collision lowers the grasp this far into the tray floor
