# @package _global_
# Original SRCNN baseline (paper Fig. 3a): bicubic x k, then 9-1-5 convolutions with 64/32 filters.
defaults:
  - override /data: sr_pairs

model:
  _target_: training.super_resolution.SuperResolutionModule
  net:
    _target_: training.models.srcnn.OriginalSRCNN
    n1: 64
    n2: 32
  scale: 2
  channels: rgb        # as the improved model (conf/model/srcnn.yaml), so both are compared on the same input
  residual: true       # not in the paper: predict HR - bicubic(LR) (same layers); false = the paper's output
  loss: l1
  lr: 1.0e-3
  weight_decay: 0.0
  lr_min_ratio: 0.1
  time_budget_min: null
  export_name: srcnn_original
  log_crops: true
  crop_size: 128
  monitor: val/psnr
  monitor_mode: max
