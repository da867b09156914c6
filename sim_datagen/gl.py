"""Offscreen rendering backend: MuJoCo renders headless with EGL unless the user chose otherwise.

Import this module before ``mujoco`` anywhere in ``sim_datagen``.
"""

import os

os.environ.setdefault("MUJOCO_GL", "egl")
if os.environ["MUJOCO_GL"] == "egl":
    os.environ.setdefault("PYOPENGL_PLATFORM", "egl")
