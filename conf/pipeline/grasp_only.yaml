# Table 4 row "IAFFGA": no SR, no segmentation; grasp detection on the letterboxed full scene.
defaults:
  - paper
  - _self_
stages:
  sr:
    where: "off"
  segmentation: false
selection:
  method: confidence
