# @package _global_
# AFFGA-Net, the paper's baseline (Table 3): the same network as IAFFGA-Net with the BCE loss.
defaults:
  - iaffga
  - _self_

model:
  loss:
    kind: bce
  export_name: affga
