# @package _global_
# IAFFGA-Net (paper "AFFGA-Net with the optimized loss function"): AFFGA-Net + focal loss.
#   python -m training model=iaffga [experiment=grasp_cpu] [model.net.depth=101 model.net.backbone_width=1 model.net.width=1]
# Switches: model.loss.kind=focal|bce (bce = model=affga), model.net.depth=18|34|50|101, data.form=crop|scene,
# data.depth=true (RGB-D input).
defaults:
  - override /data: synth_grasp

data:
  maps:
    n_bins: ${model.net.angle_bins}   # the label maps' angle bins follow the network's (model.net.angle_bins=36 ...)

model:
  _target_: training.grasp.GraspModule
  net:
    _target_: training.models.affga.AFFGANet
    depth: 101             # ResNet depth (paper: ResNet-101, output stride 16)
    backbone_width: 1.0    # channel multiplier of the ResNet (1 = the paper)
    width: 1.0             # channel multiplier of HASP + decoder (1 = the paper: 512/256/48 ch)
    angle_bins: 120        # 3 deg bins over [0, 2 pi)
    hasp_dropout: 0.5      # paper: every HASP projection BN-ReLU-Dropout 0.5
    head_dropout: [0.5, 0.1]
    hasp_rates: [6, 12, 18]
  loss:
    kind: focal            # focal (IAFFGA-Net) | bce (AFFGA-Net)
    alpha: 0.25            # paper, Table 3 text
    gamma: 2.0             # paper
    angle_weight: 10.0     # AFFGA-Net: BCE(conf) + 10 BCE(angle) + BCE(width)
    width_weight: 1.0
  optim:
    lr: 1.0e-3             # Adam (AFFGA-Net)
    milestones: [0.2, 0.4, 0.6, 0.8]   # halved at epochs 100/200/300/400 of 500 (fractions of the run)
    gamma: 0.5
    weight_decay: 0.0
  decode:
    sigma: 1.0             # Gaussian on confidence and width
    width_scale: 200.0     # width map x 200 px
    min_distance: 10       # top-k peak_local_max
    threshold: 0.1
    jaw_px: null           # rectangle height; null = width / 2 (Cornell)
  size: ${data.size}
  depth: ${data.depth}
  form: ${data.form}
  fill: ${data.fill}
  context_px: ${data.context_px}
  export_name: iaffga
  log_samples: 4
  monitor: val/rect_acc
  monitor_mode: max
  recipe_net: {}           # per-architecture net settings of a recipe (see experiment=grasp_cpu)
