"""Data I/O: the LabelMe reader (users' own photos and the synthetic scenes alike), COCO export for
pycocotools, seeded split files, torch Datasets / Lightning DataModules and albumentations pipelines.
Knows nothing of training.
"""
