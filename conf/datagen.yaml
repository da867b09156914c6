# python -m sim_datagen out=data/synth/v1 n_scenes=600 seed=0
# Sharded: python -m sim_datagen -m shard_id='range(0,4)' num_shards=4 hydra/launcher=joblib
defaults:
  - sim: cell
  - _self_

out: data/synth/v1            # the data set root (relative to the current directory)
n_scenes: 600                 # the paper's 600 images -> 420/120/60
seed: 0                       # scene i is drawn from RNG (seed, i): independent of shards and order
shard_id: 0                   # this process writes scenes i with i % num_shards == shard_id
num_shards: 1
min_drugs: 1                  # drugs per scene, uniform in [min_drugs, max_drugs]
max_drugs: 10
split_ratios: [0.7, 0.2, 0.1] # train/val/test, as the paper
preview: 16                   # contact sheet + rerun recording of the first N scenes (0 = off)
progress: true
fsync: false                  # true: fsync each scene before its rename (safe against power loss, slower)

drop:
  spawn_region_frac: [0.4, 0.4]     # drugs fall over this fraction of the tray, around a jittered centre
  centre_jitter_frac: 0.1
  min_height_m: 0.01
  gap_m: 0.005
  max_speed_mps: 0.2          # common horizontal velocity, as out of a slanted dispensing slot
  spin_radps: 2.0

settle:
  max_sim_s: 4.0              # not settled by then -> the scene is re-drawn
  min_sim_s: 0.3
  check_every_s: 0.02
  hold_s: 0.1
  lin_tol_mps: 0.01
  ang_tol_radps: 0.2
  max_redraws: 20
  tray_tolerance_m: 0.01       # a drug may reach this far past the inner wall face (leaning on the rim), no further

randomize:
  tray_brightness: [0.65, 0.95]   # light tray (keeps the near-white Yun hard case)
  tray_tint: 0.03
  n_lights: [1, 2]            # a key light (casts shadows) and maybe a fill light
  key_diffuse: [0.3, 0.55]
  fill_diffuse: [0.1, 0.25]
  ambient: [0.25, 0.4]
  exposure: [0.75, 1.0]       # all light intensities are scaled so they sum to this (no blown-out tray)
  light_xy_m: 0.6             # lights anywhere over +-this, at light_z_m height
  light_z_m: [0.9, 1.5]
  light_cutoff_deg: 35.0      # spot cone (aimed at the tray centre); narrow = sharper shadow map
  camera_pos_jitter_m: 0.01
  camera_rot_jitter_deg: 1.5
  hue_jitter_deg: 8.0

render:
  tex_px: 96                  # cube-texture face size per drug
  shadows: true
  offsamples: 4               # MSAA samples of the RGB render (segmentation/depth always render single-sample)
  print_noise: 4.0

labels:
  min_part_px: 30             # visible parts smaller than this get no polygon
  simplify_px: 1.0
  on_top_tolerance_px: 10     # amodal-but-not-visible pixels tolerated for on_top

grasps:
  stroke_m: 0.085
  jaw_size_m: 0.02
  finger_thickness_m: 0.01
  finger_clearance_m: 0.0025
  insertion_m: 0.015
  upright_cos: 0.9
  n_along: 3
  n_angles_unconstrained: 3
  depth_tolerance_m: 0.003

depth_noise:
  enabled: true               # D435-like noise; false writes the exact rendered depth
  sigma_m_at_1m: 0.0025
  edge_threshold_m: 0.01
  edge_dropout: 0.5
  hole_rate: 0.002

lowres:
  scale: 0.5                  # 640x480 -> 320x240
  blur_sigma: [0.5, 1.2]
  noise_std: [1.0, 4.0]

hydra:
  run:
    dir: outputs/datagen/${now:%Y-%m-%d_%H-%M-%S}
  sweep:
    dir: outputs/multirun/datagen/${now:%Y-%m-%d_%H-%M-%S}
    subdir: shard_${shard_id}
  job:
    chdir: false
