# Grasp samples from the generator's scenes: <root>/<scene>/{rgb.png, depth.png, meta.json, <scene>.json},
# <root>/splits/{train,val,test}.txt. Positives: grasps that are on_top and collision_free.
_target_: datasets.grasp_data.GraspDataModule
root: ${paths.synth_default.root}
auto_generate: ${paths.synth_default}   # missing default root -> generated on first use; null: never
form: crop               # crop: the paper's isolated-target 320x320 crop | scene: the letterboxed full frame
size: 320
fill: 0                  # value of every pixel outside the target's mask (and of the padding)
depth: false             # true: RGB-D input (4 channels)
context_px: 0            # 0: the paper's masked crop; > 0 (ours): the crop keeps the pixels within this many px of
                         # the target's mask box (the neighbours that block fingers) + a target-mask input channel
batch_size: 8            # AFFGA-Net
num_workers: 1
target_maps: aga         # aga (AFFGA-Net) | grconv (set by model=grconvnet)
maps:                    # AGA confidence band along the jaw-closing line (fractions of width / jaw size)
  band_length: 0.5
  band_thickness: 0.8
  width_scale: 200.0
limit_scenes: null       # e.g. {train: 200, val: 50, test: 50} for quick runs
aug:                     # AFFGA-Net: rotation +-30 deg, scale 0.9-1.1, crop jitter, flips, colour
  rotate_deg: 30.0
  scale: [0.9, 1.1]
  p_affine: 0.9
  fliplr: 0.5
  flipud: 0.5
  brightness: 0.2
  contrast: 0.2
  saturation: 0.2
  hue: 0.02
  p_colour: 0.8
  jitter_px: 16
seed: ${seed}
