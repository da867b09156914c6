# python -m training model=yolo_easb   (lightning-hydra-template layout)
# `data` is listed before `model` so a model config can pick its data default
# (e.g. model=srcnn selects data=sr_pairs); `data=...` on the command line still wins.
# `_self_` comes first so an experiment can set the top-level keys below (torch_threads, test, seed).
defaults:
  - _self_
  - data: synth_seg
  - model: yolo_easb
  - trainer: default
  - logger: default
  - callbacks: default
  - paths: default
  - experiment: null

task_name: train_${model_name}
model_name: ${hydra:runtime.choices.model}
seed: 0
ckpt_path: null          # resume: ckpt_path=outputs/.../checkpoints/last.ckpt
test: true               # run trainer.test on the best checkpoint after fit
torch_threads: null      # e.g. 2 on a 2-core laptop; null keeps torch's default

hydra:
  run:
    dir: ${paths.output_root}/${task_name}/${now:%Y-%m-%d_%H-%M-%S}
  sweep:
    dir: ${paths.output_root}/multirun/${task_name}/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}
  job:
    chdir: false
