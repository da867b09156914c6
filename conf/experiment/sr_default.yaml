# @package _global_
# The recipe of the shipped SR default (weights/srcnn.onnx): sr_cpu's budget (20 minutes on ONE torch thread), but
# the LR is re-made from rgb.png at load time over a degradation range that INCLUDES the clean image, so the model
# does not hurt a camera whose frames are not blurred and noisy like the generator's rgb_lr.png (issue 12):
#   python -m training model=srcnn experiment=sr_default
#   python -m evaluation report=super_resolution checkpoint=<best.ckpt|srcnn.onnx> report.natural.enabled=true
# The generator's own range is blur [0.5, 1.2], noise [1, 4] (conf/datagen.yaml lowres); here half of the images
# are the clean x2 area downscale and the rest draw blur sigma from [0, 1.2] and noise std from [0, 4].
defaults:
  - sr_cpu
  - _self_

data:
  lr_source: degrade
  blur_sigma: [0.0, 1.2]
  noise_sigma: [0.0, 4.0]
  clean_fraction: 0.5     # measured (report.natural.enabled=true): 0.25 -> synthetic +4.58 dB, natural +0.10 dB
                          # (generator) / -0.58 dB (clean x2, 3 of 8 worse); 0.5 -> +3.41 / +0.15 / -0.30 dB (2 of 8
                          # worse, brick -3.98 dB: a texture the rendered scenes never show)
