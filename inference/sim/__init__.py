"""Simulated execution in MuJoCo: the one parallel-jaw gripper (``gripper``), the physical grasp trials that
rebuild a data set scene from its ``meta.json`` and execute a pixel grasp with the free-floating gripper
(``grasp_trial``), and the simulated UR5 cell (arm, controller, camera/robot implementations) that mounts
the same gripper on the flange. Everything here builds on ``sim_datagen.cell.build_cell_spec``: one scene
builder, one set of contact settings.
"""
