"""``python -m evaluation report=<name> ...`` — dispatch to ``evaluation.reports.<module>.run(cfg)``."""

from __future__ import annotations

import importlib
import os
import sys

# before torch loads: spinning OpenMP workers run ~10x slower on a busy 2-core machine
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

import hydra
from omegaconf import DictConfig


@hydra.main(version_base="1.3", config_path="../conf", config_name="eval")
def main(cfg: DictConfig) -> None:
    from datasets.errors import ConfigError, DataError
    from inference.kinematics import IKError
    from inference.planner.planner import PlanningError

    if cfg.get("torch_threads"):
        import torch

        torch.set_num_threads(int(cfg.torch_threads))
    module = importlib.import_module(f"evaluation.reports.{cfg.report.module}")
    try:
        from sim_datagen.default_set import ensure_report_data

        ensure_report_data(cfg.report)  # a missing default data_root is generated (report.*.auto_generate)
        path = module.run(cfg)
    except (DataError, ConfigError, FileNotFoundError, PlanningError, IKError) as err:
        if os.environ.get("HYDRA_FULL_ERROR") == "1":
            raise
        print(f"error: {err}", file=sys.stderr)
        sys.exit(2)
    print(f"report written: {path}")


if __name__ == "__main__":
    main()
