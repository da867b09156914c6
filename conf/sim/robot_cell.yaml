# inference.sim.cell.SimCell: the simulated UR5 cell on top of conf/sim/cell.yaml (tray, camera, contact
# settings), conf/robot/ur5.yaml (frames, arm) and conf/robot/gripper.yaml; the pile drop, labels and depth
# noise are those of conf/datagen.yaml (drop, settle, randomize, render, labels, grasps, depth_noise).
seed: 0                       # pile stream: reset(seed=i) drops pile i of stream (seed, i), as sim_datagen scene i
randomize_look: true          # lights, tray colour, camera pose jitter drawn per pile as in the data set
depth_noise: true             # D435-like depth noise on capture (conf/datagen.yaml depth_noise); invalid = NaN
settle_s: 0.3                 # physics after moving the settled pile into the arm's model (arm holding home)
tray_margin_m: 0.01           # a drug counts as in the tray when its centre is within the walls + this
arm_shadows: true             # the arm and gripper cast shadows (the data set has no arm: false removes them)
