csv:
  _target_: training.loggers.ResumableCSVLogger   # appends on resume
  save_dir: ${paths.output_dir}
  name: ""
  version: ""
