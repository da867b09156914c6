# @package hydra.launcher
# SLURM multirun via hydra-submitit-launcher: the whole sweep becomes ONE SLURM job array, and
# array_parallelism caps how many shards run at once. Example (out must be on a shared file system):
#   python -m sim_datagen -m out=/shared/synth/v2 n_scenes=60000 num_shards=64 shard_id='range(0,64)' \
#       hydra/launcher=submitit_slurm hydra.launcher.partition=cpu
# Re-submitting the same command resumes: finished scenes are skipped.
_target_: hydra_plugins.hydra_submitit_launcher.submitit_launcher.SlurmLauncher
submitit_folder: ${hydra.sweep.dir}/.submitit/%j
timeout_min: 240
cpus_per_task: 2
gpus_per_node: null
tasks_per_node: 1
mem_gb: 8
nodes: 1
name: ${hydra.job.name}
stderr_to_stdout: false
partition: null
qos: null
comment: null
constraint: null
exclude: null
gres: null
cpus_per_gpu: null
gpus_per_task: null
mem_per_gpu: null
mem_per_cpu: null
account: null
signal_delay_s: 120
max_num_timeout: 0
additional_parameters: {}
array_parallelism: 64
setup:
  - export MUJOCO_GL=egl
