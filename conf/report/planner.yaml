# python -m evaluation report=planner [report.problems=20 report.seeds=3 for a quick run]
defaults:
  - /planner@planners.pso: pso
  - /planner@planners.ipso: ipso
  - /planner@planners.exact: exact
  - _self_

module: planner
problems: 100          # random pick-and-place problems (tray -> dispensing box)
problem_seed: 0
seeds: 10              # optimiser seeds per problem (pso, ipso)
other_constraint: true # also run both PSOs with the other constraint mode (smaller table) ...
other_constraint_problems: 20  # ... on the first problems (fixed + random)
ablation: true         # IPSO with each part switched off ...
ablation_problems: 20  # ... on the first problems
toppra: true           # the toppra reference (report only, never in the runtime path)
toppra_problems: 100
toppra_grid: 1000
timing_repeats: 20     # repeated plans on the fixed problem for the wall-time table
cell:                  # pick / place regions (base frame); the tray and box centres, place_height and
  tray_size: [0.20, 0.16]   # approach_height come from conf/robot/ur5.yaml (inference.cell_layout) unless
  box_size: [0.10, 0.10]    # set here, e.g. +report.cell.approach_height=0.2
  grasp_height: 0.03
