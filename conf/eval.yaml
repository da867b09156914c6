# python -m evaluation report=segmentation checkpoint=...
# Each conf/report/<name>.yaml sets `module:`, a module under evaluation/reports with run(cfg) -> Path.
defaults:
  - report: segmentation
  - paths: default
  - _self_

checkpoint: null
seed: 0
torch_threads: 2
report_dir: ${paths.output_root}/reports/${hydra:runtime.choices.report}/${now:%Y-%m-%d_%H-%M-%S}

hydra:
  run:
    dir: ${report_dir}
  job:
    chdir: false
