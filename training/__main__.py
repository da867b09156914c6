"""``python -m training model=yolo_easb`` — thin Hydra entry point (see ``conf/train.yaml``)."""

from __future__ import annotations

import os
import sys

# before torch loads: spinning OpenMP workers run ~10x slower on a busy 2-core machine
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

import hydra
from omegaconf import DictConfig

from training.train import train


@hydra.main(version_base="1.3", config_path="../conf", config_name="train")
def main(cfg: DictConfig) -> float | None:
    from datasets.errors import ConfigError, DataError

    try:
        metrics = train(cfg)
    except (DataError, ConfigError, FileNotFoundError) as err:
        if os.environ.get("HYDRA_FULL_ERROR") == "1":
            raise
        print(f"error: {err}", file=sys.stderr)
        sys.exit(2)
    except hydra.errors.InstantiationException as err:
        cause = err.__cause__
        if isinstance(cause, (DataError, ConfigError, FileNotFoundError)) and os.environ.get("HYDRA_FULL_ERROR") != "1":
            print(f"error: {cause}", file=sys.stderr)
            sys.exit(2)
        raise
    monitor = cfg.model.get("monitor")
    return metrics.get(monitor) if monitor else None


if __name__ == "__main__":
    main()
