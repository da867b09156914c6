"""A Lightning logger that writes training scalars (and, via ``experiment``, images) to a rerun ``.rrd``.

rerun 0.41 has no Lightning integration; this is the small ``Logger`` subclass it needs.
"""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Any

from lightning.pytorch.loggers import CSVLogger, Logger
from lightning.pytorch.loggers.csv_logs import ExperimentWriter
from lightning.pytorch.loggers.logger import rank_zero_experiment
from lightning.pytorch.utilities import rank_zero_only


class RerunLogger(Logger):
    """Scalars go to ``metrics/<name>`` on the ``step`` timeline; ``experiment`` is the RecordingStream."""

    def __init__(self, save_path: str | Path, application_id: str = "pharmagrasp", recording_id: str | None = None):
        super().__init__()
        self._save_path = Path(save_path)
        self._application_id = application_id
        self._recording_id = recording_id
        self._rec = None

    @property
    def name(self) -> str:
        return "rerun"

    @property
    def version(self) -> str:
        return self._recording_id or "0"

    @property
    def save_dir(self) -> str:
        return str(self._save_path.parent)

    @property
    @rank_zero_only
    def experiment(self):
        if self._rec is None:
            import rerun as rr

            self._save_path.parent.mkdir(parents=True, exist_ok=True)
            self._rec = rr.RecordingStream(self._application_id, recording_id=self._recording_id)
            self._rec.save(str(free_path(self._save_path)))
        return self._rec

    @rank_zero_only
    def log_metrics(self, metrics: dict[str, float], step: int | None = None) -> None:
        import rerun as rr

        rec = self.experiment
        rec.set_time("step", sequence=int(step or 0))
        for key, value in metrics.items():
            try:
                rec.log(f"metrics/{key}", rr.Scalars(float(value)))
            except (TypeError, ValueError):
                continue

    @rank_zero_only
    def log_hyperparams(self, params: Any, *args: Any, **kwargs: Any) -> None:
        import rerun as rr

        self.experiment.log("hparams", rr.TextDocument(str(params)), static=True)

    @rank_zero_only
    def finalize(self, status: str) -> None:
        if self._rec is not None:
            self._rec.flush()


def free_path(path: Path) -> Path:
    """``path`` if it does not exist, else the first free ``<stem>.<k><suffix>``: a run resumed into its folder
    (``ckpt_path=... hydra.run.dir=<run>``) adds ``run.1.rrd`` instead of overwriting the killed run's recording
    (open both: ``rerun run.rrd run.1.rrd``)."""
    k = 0
    while path.exists() and path.stat().st_size > 0:
        k += 1
        path = path.with_name(f"{path.name.split('.')[0]}.{k}{path.suffix}")
    return path


class ResumableCSVLogger(CSVLogger):
    """Lightning's CSVLogger, except that an existing ``metrics.csv`` in the run folder is appended to, not
    deleted (Lightning 2.6 removes it when the folder is not empty): a run resumed into its own folder keeps the
    rows of the run it resumes, then adds its own (steps after the checkpoint's step may appear twice, once from
    the killed run and once from the resume)."""

    @property
    @rank_zero_experiment
    def experiment(self):
        if self._experiment is None:
            self._fs.makedirs(self.root_dir, exist_ok=True)
            self._experiment = _AppendingWriter(log_dir=self.log_dir)
        return self._experiment


class _AppendingWriter(ExperimentWriter):
    def _check_log_dir_exists(self) -> None:  # keep metrics.csv; start from its columns
        if self._fs.isfile(self.metrics_file_path):
            with self._fs.open(self.metrics_file_path, "r", newline="") as fh:
                header = next(csv.reader(fh), [])
            self.metrics_keys = sorted(header)


def find_rerun(trainer) -> RerunLogger | None:
    """The trainer's RerunLogger, if one is configured (modules use it to log sample predictions)."""
    for logger in getattr(trainer, "loggers", []) or []:
        if isinstance(logger, RerunLogger):
            return logger
    return None
