# @package _global_
# The recipe of the shipped SR default (weights/srcnn.onnx): sr_cpu's budget (20 minutes on ONE torch thread), but
# the LR is re-made from rgb.png at load time over a degradation range that INCLUDES the clean image, so the model
# does not hurt a camera whose frames are not blurred and noisy like the generator's rgb_lr.png (issue 12):
#   python -m training model=srcnn experiment=sr_default
#   python -m evaluation report=super_resolution checkpoint=<best.ckpt|srcnn.onnx> report.natural.enabled=true
# 70 % of the images are the clean x2 area downscale; the rest get the generator's own degradation (blur sigma
# [0.5, 1.2] AND noise std [1, 4], conf/datagen.yaml lowres), so a blurred input is always a noisy one and a clean
# one never is; 500 procedural textures (grain, bricks, gratings, print) join the training split.
defaults:
  - sr_cpu
  - _self_

data:
  lr_source: degrade
  blur_sigma: [0.5, 1.2]   # measured (synthetic / natural generator / natural clean, dB over bicubic): blur and
  noise_sigma: [1.0, 4.0]  # noise coupled as the generator couples them -> +3.94 / +0.50 / +0.003 (brick -2.23);
                           # drawn independently from [0, 1.2] x [0, 4] (shipped before) -> +3.47 / +0.32 / -0.09
                           # (brick -3.73): a blurred but noiseless input taught the model to sharpen clean ones
                           # seed=1 of this recipe: +2.74 / +0.27 / -0.12 (4542 steps at the 21-min cap): the
                           # clean-photo win is seed 0's, not the recipe's (README "Super-resolution")
  clean_fraction: 0.7     # with the coupled draws: 0.8 -> +3.71 / +0.21 / -0.32 (brick -4.44). Earlier,
                          # measured with the independent draws above (report.natural.enabled=true; synthetic =
                          # generator's LR / natural generator / natural clean x2, dB over bicubic): 0.25 -> +4.58 / +0.10 / -0.58; 0.5 -> +3.41 / +0.15 /
                          # -0.30; 0.5 + textures -> +3.45 / +0.29 / -0.16; 0.7 + textures -> +3.47 / +0.32 /
                          # -0.09; 0.9 + textures -> +3.21 / +0.24 / -0.14. brick (soft mortar edges the scenes never show)
                          # lost 3.7-4.1 dB at each of those settings and kept the clean mean below bicubic
  texture_images: 500     # + procedural textures in the train split (datasets/sr_textures.py)
  texture_soft_fraction: 0.0   # measured: 1000 textures, half softened (data.texture_images=1000
                          # data.texture_soft_fraction=0.5) -> +3.20 / +0.34 / -0.05 (brick -3.63, 1 of 8 photos worse):
                          # not shipped, the clean mean stays below bicubic and the synthetic gain drops 0.27 dB
  # also measured, not shipped (synthetic / natural generator / natural clean): model.loss=mse -> +3.79 / +0.44 /
  # -0.16; mse + data.hr_soft_fraction=0.3 (train scenes' HR blurred, sigma 1.6-3.0) -> +3.72 / +0.35 / -0.27;
  # mse + hr_soft_fraction=0.6 -> +3.62 / +0.41 / -0.27
