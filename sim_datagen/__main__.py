"""``python -m sim_datagen out=data/synth/v1 n_scenes=600 seed=0`` (config: conf/datagen.yaml).

Sharding on one machine (4 processes fill ONE data set; scene i is written by shard i % num_shards):

    python -m sim_datagen -m out=data/synth/v1 n_scenes=600 shard_id='range(0,4)' num_shards=4 hydra/launcher=joblib

On a SLURM cluster (conf/hydra/launcher/submitit_slurm.yaml; the sweep becomes one job array, capped by
``hydra.launcher.array_parallelism``; ``out`` must be on a file system shared by the nodes):

    python -m sim_datagen -m out=/shared/synth/v1 n_scenes=60000 shard_id='range(0,64)' num_shards=64 \\
        hydra/launcher=submitit_slurm hydra.launcher.partition=cpu

Re-running the same command skips finished scenes and completes the set; every run rewrites
splits/{train,val,test}.txt and catalog.yaml from the finished scenes at the end.
"""

from __future__ import annotations

import os
import sys
import warnings

import hydra
from omegaconf import DictConfig

from sim_datagen import gl  # noqa: F401  (MUJOCO_GL=egl before mujoco loads)

# conf/hydra/launcher/*.yaml restate the plugins' keys under the plugins' names; Hydra warns about that.
warnings.filterwarnings("ignore", message=".*validated against ConfigStore schema.*")


@hydra.main(version_base="1.3", config_path="../conf", config_name="datagen")
def main(cfg: DictConfig) -> None:
    from datasets.errors import ConfigError, DataError
    from sim_datagen.run import run

    try:
        summary = run(cfg)
    except (ConfigError, DataError) as err:
        if os.environ.get("HYDRA_FULL_ERROR") == "1":
            raise
        print(f"error: {err}", file=sys.stderr)
        sys.exit(2)
    print(
        f"sim_datagen: shard {summary['shard_id']} wrote {summary['generated']} scene(s) to {summary['out']} "
        f"in {summary['wall_s']} s ({summary['scenes_per_s']} scenes/s); splits {summary['splits']}"
    )


if __name__ == "__main__":
    main()
