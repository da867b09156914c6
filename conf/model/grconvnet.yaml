# @package _global_
# GR-ConvNet (Kumra et al. 2020), the outside comparator of Table 3: Q, cos 2θ, sin 2θ, width; smooth-L1.
#   python -m training model=grconvnet [experiment=grasp_cpu]
defaults:
  - override /data: synth_grasp

data:
  target_maps: grconv      # Q / cos / sin / width on the middle third of each rectangle

model:
  _target_: training.grasp.GraspModule
  net:
    _target_: training.models.grconvnet.GRConvNet
    channels: 32           # GR-ConvNet's channel size (about 1.9 M parameters)
    n_residual: 5
    dropout: 0.1
  optim:
    lr: 1.0e-3             # Adam
    milestones: [0.2, 0.4, 0.6, 0.8]
    gamma: 0.5
    weight_decay: 0.0
  decode:
    sigma_q: 2.0
    sigma_angle: 2.0
    sigma_width: 1.0
    width_scale: 150.0
    min_distance: 20
    threshold: 0.2
    jaw_px: null
  size: ${data.size}
  depth: ${data.depth}
  form: ${data.form}
  fill: ${data.fill}
  context_px: ${data.context_px}
  export_name: grconvnet
  log_samples: 4
  monitor: val/rect_acc
  monitor_mode: max
  recipe_net: {}           # per-architecture net settings of a recipe (see experiment=grasp_cpu)
