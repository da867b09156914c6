# python -m sim_datagen.relabel root=data/synth/v2   (sim_datagen/relabel.py)
root: data/synth/v1           # the data set to bring to the current grasp-label rule
splits: null                  # e.g. [test]; null = every scene_* folder
limit: null                   # at most this many scenes (after sharding)
shard_id: 0                   # this process relabels scenes i with i % num_shards == shard_id
num_shards: 1
max_visible_change: 0.01      # a re-render whose visible pixels differ more than this fraction is left alone
force: false                  # redo scenes already at the current grasp_labels version
grasps:                       # denser candidates than the set's (null: the set's own): the list is made again,
  n_along: null               # and the old candidates must be among the new ones: n_along 3 -> 5, 7, ...
  n_angles_unconstrained: null
progress: true

hydra:
  run:
    dir: outputs/relabel/${now:%Y-%m-%d_%H-%M-%S}
  output_subdir: null
  job:
    chdir: false
