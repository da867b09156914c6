# python -m inference episodes=50 seed=0 perception=oracle|learned 'order="Amo:2,Ban:1"' faults=all10
# The simulated UR5 cell clears 10-drug piles (or fills an order) with the multi-stage pipeline; one
# rerun .rrd per episode, one JSON line per attempt, a Markdown summary (Table 5 layout).
defaults:
  - sim: cell                 # the cell of sim_datagen (tray, D435 camera, catalog, contact settings)
  - pipeline: paper           # stages: SR -> YOLO-EASB -> selection -> IAFFGA-Net (each switchable)
  - planner: exact            # 3-5-3 segment times: exact | ipso (the paper's) | pso; chosen by measurement
                              # (the cell layout is conf/robot/ur5.yaml; override a key of it with
                              # +robot.<key>=..., e.g. +robot.box.wall_height_m=0.07, merged over that file)
  - faults: none              # faults=all10: every fault injected at 10 %
  - _self_

perception: oracle            # oracle (the simulator's masks, completeness, grasps) | learned (ONNX models)
episodes: 1
seed: 0                       # episode k uses pile seed seed + k
n_drugs: 10
classes: null                 # restrict the pile to these classes (list of short names), null = any
order: null                   # "Amo:2,Ban:1": pick only these classes and counts; null = clear the tray
out: outputs/infer/${now:%Y-%m-%d_%H-%M-%S}
resume: true                  # skip seeds already in ${out}/episodes.jsonl
record: true                  # a rerun .rrd per episode
strip: false                  # a PNG strip of the camera view at each attempt
progress: true
threads: 1                    # onnxruntime / OpenCV threads

episode:
  n_drugs: ${n_drugs}         # the pile size the loop budgets attempts for (top-level n_drugs)
  max_consecutive_failures: 2 # VGN / GIGA protocol
  perceive_retries: 2         # captures that find nothing, in a row, before "nothing graspable"
  max_attempts: 0             # 0 = 2 * n_drugs + 5
  min_lift_m: 0.05            # success: lifted >= 5 cm between the fingers ...
  release_settle_s: 0.2       # ... and inside the box this long after the release (was 0.4)
  recover_to_park: true       # not in the paper: a grasp that missed or slipped over the tray recovers to the push's
                              # park pose beside it (pipeline.push.park_y_m), not to the capture pose above the box

planner:
  limits:
    tcp_speed:
      enabled: true           # the paper's lab-safe 250 mm/s TCP cap (limits.tcp_speed.cap)

hydra:
  run:
    dir: ${out}
  sweep:
    dir: outputs/multirun/infer/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}
  job:
    chdir: false
