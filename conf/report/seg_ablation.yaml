# python -m evaluation report=seg_ablation [report.quick=true] [report.runs_from=outputs/multirun/...]
# The paper's Table 2: 4 variants x seeds, same budget, scored on the test split (mean ± s.d. over seeds).
module: seg_ablation
variants:                 # row name -> training overrides (keys of conf/model/yolo_easb.yaml)
  YOLOv5: [model=yolov5_seg]
  YOLOv5+E-A-SPPFCSPC: [model=yolov5_seg, model.net.spp=e_a_sppfcspc]
  YOLOv5+BiFPNC: [model=yolov5_seg, model.net.neck=bifpnc]
  YOLO-EASB: [model=yolo_easb]
seeds: [0, 1]
only: null                # a list of row names: train/score only these now, e.g. report.only=['YOLO-EASB']
# Shared by every run: the CPU recipe (n scale, imgsz 320, AdamW, compiled forward) for a fixed 2 epochs of the
# 2100 training scenes of data/synth/v2 (4200 images, ~6 min per run on 2 cores), validated once at the end.
# A fixed epoch count, not a time budget, so a slower variant is not handed fewer updates.
# Two seeds at once on a 2-core machine (the runs are cached per variant/seed, so both share one report_dir):
#   python -m evaluation report=seg_ablation report.seeds=[0] torch_threads=1 report_dir=R &
#   python -m evaluation report=seg_ablation report.seeds=[1] torch_threads=1 report_dir=R; then report.seeds=[0,1]
budget: [experiment=seg_cpu, model.net.head=anchor, trainer.max_epochs=2, trainer.max_time=null, trainer.check_val_every_n_epoch=2]
quick: false                          # true: quick_budget instead, a CPU smoke of the whole study
quick_budget: [experiment=seg_smoke, model.net.head=anchor, trainer.max_epochs=2, data.limit_scenes=16]
flat_tol: 0.005                       # a run's curve has flattened when its last two validations differ by <= this
runs_from: null                       # a folder of finished Hydra runs to score instead of training
eval:                                 # how each best checkpoint is scored (as report=segmentation)
  data_root: ${paths.synth_default.root}
  auto_generate: ${paths.synth_default}   # missing default data_root -> generated on first use; null: never
  split: test
  val_fraction: 0.2
  test_fraction: 0.1
  split_seed: 0
  limit: null
  classes: null
  imgsz: null                         # null: the rectangular letterbox of the run's training imgsz
  conf: 0.001
  iou: 0.6
  max_det: 300
  multi_label: false
  pr_conf: 0.25
  threads: 2
  overlays: 0
