# @package _global_
# The recipe of the shipped SR default (weights/srcnn.onnx): sr_cpu's budget (20 minutes on ONE torch thread), but
# the LR is re-made from rgb.png at load time over a degradation range that INCLUDES the clean image, so the model
# does not hurt a camera whose frames are not blurred and noisy like the generator's rgb_lr.png (issue 12):
#   python -m training model=srcnn experiment=sr_default
#   python -m evaluation report=super_resolution checkpoint=<best.ckpt|srcnn.onnx> report.natural.enabled=true
# The generator's own range is blur [0.5, 1.2], noise [1, 4] (conf/datagen.yaml lowres); here a quarter of the images
# are the clean x2 area downscale and the rest draw blur sigma from [0, 1.2] and noise std from [0, 4].
defaults:
  - sr_cpu
  - _self_

data:
  lr_source: degrade
  blur_sigma: [0.0, 1.2]
  noise_sigma: [0.0, 4.0]
  clean_fraction: 0.25
