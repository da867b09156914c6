"""Synthetic data: the MuJoCo cell (tray, top-down D435 camera, the 10-drug catalog with procedural
package art), the scene composer that drops drugs into settled cluttered piles, and the writers of the
data contract (rgb, depth, degraded LR copy, LabelMe JSON, meta.json with completeness and analytic
grasps). Entry point: ``python -m sim_datagen``. Knows nothing of training.
"""
