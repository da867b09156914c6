"""Inference and execution: the runtime pipeline over exported ONNX models (onnxruntime), NMS and mask
assembly on numpy/OpenCV, grasp selection by mask completeness, 3-D grasp poses, UR5 kinematics, the
3-5-3 trajectory planner with the improved PSO, and the robot/camera interfaces with the simulated UR5
executor. Never imports ``training``: it runs from exported artifacts only.
"""

__all__ = ["EpisodeRunner", "GraspDetector", "GraspSelector", "Pipeline", "Planner", "Segmenter", "SuperResolver"]

_NOUNS = {
    "EpisodeRunner": "inference.episode",
    "GraspDetector": "inference.grasp_detector",
    "GraspSelector": "inference.selection",
    "Pipeline": "inference.pipeline",
    "Planner": "inference.planner.planner",
    "Segmenter": "inference.segmenter",
    "SuperResolver": "inference.super_resolution",
}


def __getattr__(name: str):
    """The public nouns, imported on first use (onnxruntime only loads when a model is)."""
    if name in _NOUNS:
        import importlib

        return getattr(importlib.import_module(_NOUNS[name]), name)
    raise AttributeError(f"module 'inference' has no attribute {name!r}")
