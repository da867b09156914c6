# python -m evaluation report=paper [report.models_dir=models] [report.out=reports/paper] [report.train_studies=false]
# Every table of the paper in its layout -> <out>/paper.md (+ each section's folder, PNG figures), and the claims
# section: the paper's numbers (conf/claims/paper.yaml) beside ours with computed verdicts. Each section is
# also its own report (report=segmentation | seg_ablation | grasp | super_resolution | framework | planner |
# picking); the same out folder resumes the long ones (the studies per run, Table 4 per scene, Table 5 per
# episode). A section whose inputs are missing says what is missing and the command that makes it.
defaults:
  - segmentation@sections.segmentation
  - seg_ablation@sections.seg_ablation
  - grasp@sections.grasp
  - super_resolution@sections.super_resolution
  - framework@sections.framework
  - planner@sections.planner
  - picking@sections.picking
  - _self_

module: paper
out: reports/paper           # the report folder (fixed, so a re-run resumes)
smoke: false                 # true (report=quick): every page says the numbers are a smoke test
models_dir: null             # null: models/ if it holds every card, else weights/ (inference.model_dir)
                             # yolo_easb / iaffga / srcnn (+ srcnn_original) .onnx + .json model cards
data_root: ${paths.data_dir}/synth/v2
train_studies: true          # false: Tables 2 and 3 (rows) report their unfinished runs instead of training them
reuse: []                    # sections read from an earlier run of this out folder instead of re-run
order: [segmentation, seg_ablation, grasp, super_resolution, framework, planner, picking]
claims_file: null            # null: conf/claims/paper.yaml
commands:                    # how each missing input is made (printed in the report); `make weights` makes all models
  data: python -m sim_datagen out={data_root} n_scenes=3000 seed=0
  segmenter: "make weights, or: python -m training model=yolo_easb experiment=seg_cpu; python -m training.export
    checkpoint=<run>/checkpoints/best-*.ckpt out={models_dir} name=yolo_easb"
  grasp: "make weights, or: python -m training model=iaffga experiment=grasp_cpu; python -m training.export
    checkpoint=<run>/checkpoints/best-*.ckpt out={models_dir} name=iaffga"
  iaffga_scene: "make weights, or: python -m training model=iaffga experiment=grasp_cpu data.form=scene; python -m
    training.export checkpoint=<run>/checkpoints/best-*.ckpt out={models_dir} name=iaffga_scene"
  sr: "make weights, or: python -m training model=srcnn experiment=sr_default; python -m training.export
    checkpoint=<run>/checkpoints/best-*.ckpt out={models_dir} name=srcnn"
sections:
  segmentation:              # Table 1: the shipped YOLO-EASB per class
    data_root: ${report.data_root}
    overlays: 4
  seg_ablation:              # Table 2: 4 variants x 2 seeds at the recipe's budget (30 epochs, validated every 3)
    budget: [experiment=seg_cpu, trainer.max_time=null]
    eval:
      data_root: ${report.data_root}
  grasp:                     # Table 3: the shipped IAFFGA (+ physical trials) and the 3-model study
    data_root: ${report.data_root}
    study:
      enabled: true
    speed_configs: null      # report=grasp times the paper's ResNet-101 AFFGA-Net too; not a paper number
  super_resolution:
    data_root: ${report.data_root}
  framework:                 # Table 4
    data_root: ${report.data_root}
    models_dir: ${report.models_dir}
  picking:                   # Table 5
    models_dir: ${report.models_dir}
