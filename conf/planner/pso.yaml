# Standard PSO (the paper's comparator): constant inertia, c1 = c2.
# python -m evaluation report=planner planner@report.planners.pso=pso ... ; Planner.from_config(cfg.planner)
defaults:
  - limits: ur5
  - /robot@robot: ur5              # conf/robot/ur5.yaml, the cell frame convention (the tool offset)
  - _self_

optimiser: pso
seed: 0
default_durations: [1.0, 2.0, 1.0]   # the un-optimised 3-5-3 ("before planning"), seconds
max_duration: 60.0                   # a plan longer than this is an error (e.g. an unreachable TCP cap)
kinematics:
  model: ur5
  tool_offset: ${..robot.tool_offset}   # flange -> TCP of the mounted gripper (conf/robot/ur5.yaml)
swarm:
  n_particles: 30
  n_iterations: 100
  bounds: [0.05, 5.0]       # seconds per segment
  velocity_clamp: 0.2       # fraction of the bound range
  constraint: penalty       # penalty | repair (see inference/planner/pso.py)
  penalty_weight: 100.0     # seconds per unit of the time-scale violation k - 1
  inertia: 0.729
  c1: 1.49445
  c2: 1.49445
