# No fault injected (rates per chance, see inference/faults.py).
ik: 0.0
plan: 0.0
slip: 0.0
depth: 0.0
model_empty: 0.0
collision: 0.0
collision_depth_m: 0.03
