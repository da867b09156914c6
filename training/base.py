"""What every PharmaGrasp LightningModule shares: its class path is stored in the checkpoint so
``python -m training.export`` can rebuild it, and it knows how to export itself to ONNX."""

from __future__ import annotations

from pathlib import Path

import lightning as L


class ExportableModule(L.LightningModule):
    """Subclasses call ``self.save_hyperparameters()`` and implement ``export_onnx``."""

    def on_save_checkpoint(self, checkpoint: dict) -> None:
        checkpoint["pharmagrasp_class"] = f"{type(self).__module__}.{type(self).__qualname__}"

    def export_onnx(self, out_dir: Path, name: str) -> dict:
        """Write ``out_dir/<name>.onnx`` and return the model card dict (written beside it as JSON)."""
        raise NotImplementedError(f"{type(self).__name__} does not implement ONNX export yet")
