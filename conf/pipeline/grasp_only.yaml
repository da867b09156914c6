# Table 4 row "IAFFGA": no SR, no segmentation; grasp detection on the letterboxed full scene, by the grasp recipe
# trained on that form (`make weights`: python -m training model=iaffga experiment=grasp_cpu data.form=scene). A net
# trained on target crops (models.grasp=iaffga.json) sees drugs at half their crop scale here.
defaults:
  - paper
  - _self_
stages:
  sr:
    where: "off"
  segmentation: false
selection:
  method: confidence
models:
  grasp: iaffga_scene.json
