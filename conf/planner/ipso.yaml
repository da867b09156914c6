# The paper's improved PSO: cosine inertia, dynamic c1/c2, logistic chaotic init, tent-map perturbation.
# Every part can be switched off, e.g. planner.improved.perturbation=false.
defaults:
  - limits: ur5
  - /robot@robot: ur5              # conf/robot/ur5.yaml, the cell frame convention (the tool offset)
  - _self_

optimiser: ipso
seed: 0
default_durations: [1.0, 2.0, 1.0]
max_duration: 60.0
kinematics:
  model: ur5
  tool_offset: ${..robot.tool_offset}   # flange -> TCP of the mounted gripper (conf/robot/ur5.yaml)
swarm:
  n_particles: 30
  n_iterations: 100
  bounds: [0.05, 5.0]
  velocity_clamp: 0.2
  constraint: penalty
  penalty_weight: 100.0
  inertia: 0.729    # used only with improved.nonlinear_inertia=false
  c1: 1.49445       # used only with improved.dynamic_learning=false
  c2: 1.49445
improved:
  nonlinear_inertia: true
  w_max: 0.86       # paper
  w_min: 0.44       # paper
  dynamic_learning: true
  c11: 1.3          # paper
  c21: 1.3          # paper
  chaotic_init: true
  logistic_mu: 4.0
  perturbation: true
  tent_phi: 0.6     # paper
  stall_iterations: 5      # open in the paper: "prematurely converged" = pbest unchanged this long
  perturb_fraction: 0.2    # open in the paper: at most this share of the swarm per iteration
  alpha_start: 0.2         # open in the paper: α decays geometrically from alpha_start ...
  alpha_end: 0.002         # ... to alpha_end
