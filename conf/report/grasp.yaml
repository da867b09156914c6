# python -m evaluation report=grasp checkpoint=outputs/grasp/main_iaffga_s0/checkpoints/best-XXX.ckpt
#   [report.study.enabled=true] [report.physical.max_targets=300]
# checkpoint: a grasp .ckpt (exported into the report folder) or an exported .onnx with its card.
module: grasp
data_root: ${paths.synth_default.root}
auto_generate: ${paths.synth_default}   # missing default data_root -> generated on first use; null: never
split: test
limit_scenes: null          # score only the first N test scenes
threads: 2                  # onnxruntime intra-op threads (the fps target is for 2)
timing_targets: 40          # test targets timed (x 3 repeats)
physical:
  enabled: true
  max_targets: null         # null: every test target; else a seeded subset of this many per category
  no_positive: true         # also trial the top-1 grasp on the targets without a positive (own category)
  workers: 1
study:                      # Table 3 rows; runs cached under <report_dir>/runs/<model>_s<seed>/
  enabled: false
  models: [iaffga, affga, grconvnet]
  seeds: [0, 1]
  # one budget for every row: a fixed number of optimizer steps (the same samples seen), not wall clock, so a
  # slower network or a busier machine does not get fewer updates. 5400 steps (43,200 crops at batch 8)
  # with the recipe's own lr halvings at 0.2/0.4/0.6/0.8 of the run: what the shipped 70-min recipe made on
  # the Zen 2 host (5253 steps, best at 5100; the scene-form run's best was at step 5400). The earlier budget, its
  # first 1800 steps (lr halved once at 1044), was measured not converged: none of the six curves had flattened
  # and the seeds differed by 15-50 points (README, Table 3 on labels v1). Validated every 300 steps on 100 val
  # scenes; ~45 min a run at 2 threads on a Zen 5 host.
  budget: [experiment=grasp_cpu, trainer.max_time=null, ++trainer.max_steps=5400, trainer.val_check_interval=300,
           "data.limit_scenes={train: null, val: 100, test: 100}"]
  limit_scenes: null        # test scenes scored per run (null: the whole split, as the main model)
  timing_targets: 20
  physical_targets: 100     # seeded subset of the positive test targets trialled per run (0 = none)
  # time every run's exported model again in the aggregating call, one after the other (the fps column): a run
  # is scored beside whatever trains at the time, and a network's speed depends on its architecture only
  retime: true
speed_configs:              # untrained networks timed in onnxruntime (decode included)
  affga_resnet18_cpu_default: {_target_: training.models.affga.AFFGANet, depth: 18, backbone_width: 0.25, width: 0.125}
  affga_resnet101_paper: {_target_: training.models.affga.AFFGANet, depth: 101, backbone_width: 1.0, width: 1.0}
  affga_resnet18_full_width: {_target_: training.models.affga.AFFGANet, depth: 18, backbone_width: 1.0, width: 1.0}
speed_repeats: 5
depth_check:                # the network's top-k re-ordered by the finger footprints on the scene's depth
  enabled: false            # (inference.grasp_check); false: the network's top-1 alone (the paper's Table 3)
  top_k: 10                 # candidates drawn from the confidence map ...
  min_distance: 5           # ... peaks this far apart [px] ...
  threshold: 0.05           # ... scoring at least this
  slide_px: [4, 8, 12]      # all blocked: slide the first candidates along their jaws ...
  slide_candidates: 5       # ... (these many), the first free slide goes first
  blocked_order: clearance  # then the blocked ones by room for the fingers | score
