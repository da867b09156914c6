"""Training: the neural networks of the paper (one architecture per file under ``training/models``),
their LightningModules and losses, the Hydra entry point ``python -m training model=...`` and the
ONNX export ``python -m training.export``. Imports ``datasets``; nothing outside ``evaluation``
imports ``training``.
"""
