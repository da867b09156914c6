# @package _global_
# Improved SRCNN (paper Fig. 3b): python -m training model=srcnn [experiment=sr_cpu] [model.channels=y] [model.net.d=32]
defaults:
  - override /data: sr_pairs

model:
  _target_: training.super_resolution.SuperResolutionModule
  net:
    _target_: training.models.srcnn.ImprovedSRCNN
    d: 56              # feature-extraction / expanding filters (paper)
    s: 12              # shrinking / mapping filters (paper)
    m: 4               # number of 3x3 mapping layers (paper)
  scale: 2             # k, the deconvolution stride = upscaling factor (paper)
  # y (paper: c = 1, chroma bicubic) | rgb. rgb measured better: data/synth/dev, 300 steps each, same recipe,
  # val PSNR-Y gain over bicubic +0.68 dB (rgb) vs +0.26 dB (y) (issue 4 closing note)
  channels: rgb
  residual: true       # not in the paper: predict HR - bicubic(LR) (same layers); false = the paper's output
  loss: l1             # l1 | mse
  lr: 1.0e-3           # Adam
  weight_decay: 0.0
  lr_min_ratio: 0.1    # cosine decay to lr * lr_min_ratio
  time_budget_min: null  # wall-clock recipes: the cosine also follows minutes elapsed / this budget
  export_name: srcnn
  log_crops: true      # LR | bicubic | SR | HR crops to rerun each validation epoch
  crop_size: 128
  monitor: val/psnr
  monitor_mode: max
