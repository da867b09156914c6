# @package hydra.launcher
# Local parallel multirun (hydra-joblib-launcher). Used by the sharded data generation:
#   python -m sim_datagen -m shard_id='range(0,4)' num_shards=4 hydra/launcher=joblib
# Every shard is a separate process (loky backend) writing into the same data set.
_target_: hydra_plugins.hydra_joblib_launcher.joblib_launcher.JoblibLauncher
n_jobs: -1            # concurrent jobs; -1 = one per CPU
backend: null         # inferred from prefer/require (loky processes)
prefer: processes
require: null
verbose: 0
timeout: null
pre_dispatch: 2*n_jobs
batch_size: auto
temp_folder: null
max_nbytes: null
mmap_mode: r
