# @package _global_
# CPU recipe (<= 90 min on this 2-core machine), the same for all three Table-3 rows:
#   python -m training model=iaffga experiment=grasp_cpu     (also model=affga, model=grconvnet)
# A wall-clock budget (trainer.max_time); the lr halvings follow the fraction of the budget spent
# (GraspModule.progress). The light network meets >= 20 fps in onnxruntime on 2 threads (see README).
defaults:
  - override /trainer: cpu

torch_threads: 2          # a quiet 2-core machine (1 thread was chosen when six jobs shared the cores)
data:
  root: ${paths.data_dir}/synth/v2
  batch_size: 8
  num_workers: 1
  limit_scenes: {train: null, val: 150, test: null}   # 150 of the 600 val scenes: each validation ~1 min
  maps:
    n_bins: ${model.recipe_net.AFFGANet.angle_bins}   # the label maps follow the recipe net (checked at fit start)
model:
  recipe_net:              # per architecture (class name), merged into model.net
    AFFGANet:              # the CPU default: ResNet-18 at 1/4 width, HASP/decoder at 1/8 width (fps target)
      depth: 18
      backbone_width: 0.25
      width: 0.125
      hasp_dropout: 0.1    # AFFGA's 0.5 / (0.5, 0.1) regularise a 256-channel decoder over 500 epochs; a 32-channel
      head_dropout: [0.1, 0.0]  # one with a ~10-epoch budget gets less (a choice, not an A/B measurement)
      angle_bins: 36       # 10-degree bins (paper: 120 of 3 degrees). Measured here: 120 bins left the angle
                           # unlearnt (val rect metric 0.29 at step 600, 0.32 at 2100 of a 70-min run; a constant
                           # angle), 36 bins reached 0.59 at step 600 at 1 thread; overfitting 32 crops for 200 steps:
                           # 16/32 (120 bins) vs 29/32 (36). The metric's 30-degree tolerance is 3 bins wide.
    GRConvNet:             # channels 8 (published: 32): at 320x320 the 32-channel net is ~18 GMAC (0.4 fps in
      channels: 8          # onnxruntime here); 8 channels is ~1 GMAC, the compute class of the CPU IAFFGA-Net
trainer:
  min_epochs: 0            # conf/trainer/default.yaml's min_epochs=1 keeps a run going past max_time until the
                           # 8141-crop epoch ends (seen: "Time limit reached" ignored at 71 min, step 510 of 1017)
  max_epochs: 500
  max_time: "00:01:10:00"  # + data set-up (~1.5 min) and the final test pass (~3 min): < 90 min
  val_check_interval: 300  # validate every 300 steps
  check_val_every_n_epoch: null
  log_every_n_steps: 20
callbacks:
  early_stopping:
    patience: 1000
