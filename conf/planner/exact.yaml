# The exact optimum T*: closed-form time scale per ratio t1:t2:t3 + a 2-D search over the log-ratios.
defaults:
  - limits: ur5
  - /robot@robot: ur5              # conf/robot/ur5.yaml, the cell frame convention (the tool offset)
  - _self_

optimiser: exact
seed: 0
default_durations: [1.0, 2.0, 1.0]
max_duration: 60.0
kinematics:
  model: ur5
  tool_offset: ${..robot.tool_offset}   # flange -> TCP of the mounted gripper (conf/robot/ur5.yaml)
exact:
  log_ratio_range: 3.0     # search ln(t1/t2), ln(t3/t2) in [-3, 3]
  coarse_points: 16        # coarse grid per axis
  local_points: 7          # local grid per axis (odd)
  shrink: 3.0              # local step / shrink per round
  candidates: 2            # basins refined in parallel ...
  candidate_rounds: 2      # ... for this many rounds
  tolerance: 1.0e-3        # log-ratio step where the grid search hands over to the polish
  max_rounds: 60
  polish: true             # covariance-adapting evolution strategy along the valley of two active limits
  polish_samples: 24       # points per generation (one batched evaluation each)
  polish_generations: 60
  polish_tolerance: 1.0e-5 # stop when the search radius (log-ratio) is below this
  seed: 0
