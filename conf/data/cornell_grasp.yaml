# Cornell-format grasp data you bring: <root>/**/pcdXXXXr.png + pcdXXXXcpos.txt (4 lines "x y" per rectangle).
#   python -m training model=iaffga data=cornell_grasp data.root=/path/to/cornell [experiment=grasp_cpu data.root=...]
# Split 7:2:1 by a seeded permutation of the image ids; one 320x320 crop per image, centred on its rectangles.
defaults:
  - synth_grasp
  - _self_

_target_: datasets.cornell.CornellDataModule
root: ${paths.data_dir}/cornell
auto_generate: null      # Cornell data you bring: never generated
split_seed: 0
