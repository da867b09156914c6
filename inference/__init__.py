"""Inference and execution: the runtime pipeline over exported ONNX models (onnxruntime), NMS and mask
assembly on numpy/OpenCV, grasp selection by mask completeness, 3-D grasp poses, UR5 kinematics, the
3-5-3 trajectory planner with the improved PSO, and the robot/camera interfaces with the simulated UR5
executor. Never imports ``training``: it runs from exported artifacts only.
"""
