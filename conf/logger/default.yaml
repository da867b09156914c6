# metrics.csv (CSVLogger) + run.rrd (rerun, offline) in the run folder.
csv:
  _target_: training.loggers.ResumableCSVLogger   # appends on resume
  save_dir: ${paths.output_dir}
  name: ""
  version: ""
rerun:
  _target_: training.loggers.RerunLogger
  save_path: ${paths.output_dir}/run.rrd
  application_id: pharmagrasp_${task_name}
