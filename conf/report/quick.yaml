# python -m evaluation report=quick  -- report=paper end to end at tiny budgets (a smoke test, no numbers):
# a tiny synthetic set generated in a temp folder, tiny untrained models exported, 1-epoch / 1-step studies,
# 2 planner problems, 1 short episode per perception. Runs as tests/test_report_quick.py.
defaults:
  - paper@_here_
  - _self_

module: quick
smoke: true
out: ${paths.output_root}/reports/quick
data_root: null              # set to the tiny set it generates (never the default set)
work_dir: null               # null: a fresh temp folder (data + models), removed at the end
n_scenes: 6                  # tiny synthetic set: 2 train / 2 val / 2 test
max_drugs: 3
train_studies: true
sections:
  segmentation:
    overlays: 1
  seg_ablation:
    seeds: [0]
    budget: [experiment=seg_smoke, trainer.max_epochs=1, data.imgsz=64, data.num_workers=0, model.log_samples=0]
  grasp:
    timing_targets: 2
    physical:
      max_targets: 1
      no_positive: false
    study:
      seeds: [0]
      budget: [experiment=grasp_cpu, trainer.max_time=null, ++trainer.max_steps=1, trainer.val_check_interval=1,
               data.size=64, data.batch_size=2, data.num_workers=0, model.log_samples=0,
               model.recipe_net.AFFGANet.backbone_width=0.125, model.recipe_net.AFFGANet.width=0.0625,
               model.recipe_net.GRConvNet.channels=4]
      timing_targets: 2
      physical_targets: 1
  super_resolution:
    runtime_repeats: 2
    figure_images: 1
  planner:
    problems: 2
    seeds: 1
    other_constraint: false
    ablation: false
    toppra: false
    timing_repeats: 1
  picking:
    episodes: 1
    classes: [Ban, Amo]
    overrides: [record=false, progress=false, episode.max_attempts=2]
