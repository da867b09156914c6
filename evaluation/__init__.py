"""Evaluation: metrics (pycocotools mask mAP, PSNR/SSIM, the grasp rectangle metric), studies and
Markdown reports that regenerate the paper's tables. Entry point: ``python -m evaluation report=...``.
May import every other package.
"""
