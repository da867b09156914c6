"""``python -m evaluation report=quick`` -- report=paper end to end at tiny budgets, so the report code cannot rot.

A SMOKE test, not a measurement: a tiny synthetic set (``sim_datagen``, ``report.n_scenes`` scenes) in a temp
folder, tiny untrained networks exported to ONNX + model cards exactly as ``python -m training.export`` writes
them (YOLO-EASB, IAFFGA-Net, improved and original SRCNN), then every section of report=paper with the tiny
budgets of conf/report/quick.yaml (1-epoch / 1-step study runs, 2 planner problems, one short episode per
perception). Every page of the output says it is a smoke run.
"""

from __future__ import annotations

import json
import shutil
import tempfile
from pathlib import Path

from omegaconf import DictConfig, OmegaConf, open_dict

from evaluation.reports.framework import compose

SEG_INPUT_HW = (96, 128)   # the tiny segmenter's letterbox input (h, w)
GRASP_SIZE = 96            # the tiny grasp net's crop side


def make_data(root: Path, n_scenes: int, max_drugs: int) -> Path:
    """A tiny synthetic set (train / val / test about a third each) written by the real generator."""
    from sim_datagen.run import run as datagen

    cfg = compose("datagen", [f"out={root}", f"n_scenes={n_scenes}", "seed=0", "preview=0", "progress=false",
                              "min_drugs=1", f"max_drugs={max_drugs}", "split_ratios=[0.34,0.33,0.33]"])  # fmt: skip
    datagen(cfg)
    return root


def _write_card(out: Path, name: str, card: dict) -> Path:
    (out / f"{name}.json").write_text(json.dumps(card, indent=2))
    return out / f"{name}.onnx"


def make_models(out: Path) -> Path:
    """Tiny untrained YOLO-EASB / IAFFGA-Net / SRCNNs exported into ``out`` (seeded: the same every run)."""
    import torch

    from training.grasp import GraspModule
    from training.segmentation import SegmentationModule
    from training.super_resolution import SuperResolutionModule

    out.mkdir(parents=True, exist_ok=True)
    torch.manual_seed(0)
    seg = SegmentationModule(net={"scale": "n", "spp": "e_a_sppfcspc", "neck": "bifpnc"}, imgsz=SEG_INPUT_HW[1],
                             export_size=SEG_INPUT_HW).eval()  # fmt: skip
    _write_card(out, "yolo_easb", seg.export_onnx(out, "yolo_easb"))
    net = {"_target_": "training.models.affga.AFFGANet", "depth": 18, "backbone_width": 0.125, "width": 0.0625}
    grasp = GraspModule(net=net, size=GRASP_SIZE).eval()
    _write_card(out, "iaffga", grasp.export_onnx(out, "iaffga"))
    scene = GraspModule(net=net, size=GRASP_SIZE, form="scene").eval()  # Table 4's "IAFFGA alone" row
    _write_card(out, "iaffga_scene", scene.export_onnx(out, "iaffga_scene"))
    for name, node in (
        ("srcnn", {"_target_": "training.models.srcnn.ImprovedSRCNN", "d": 8, "s": 4, "m": 1}),
        ("srcnn_original", {"_target_": "training.models.srcnn.OriginalSRCNN", "n1": 8, "n2": 4}),
    ):
        sr = SuperResolutionModule(OmegaConf.create(node), export_name=name).eval()
        _write_card(out, name, sr.export_onnx(out, name))
    return out


def run(cfg: DictConfig) -> Path:
    from evaluation.reports import paper

    rc = cfg.report
    work = Path(str(rc.work_dir)) if rc.work_dir else Path(tempfile.mkdtemp(prefix="pharmagrasp_quick_"))
    try:
        data = work / "data"
        if not (data / "splits" / "test.txt").is_file():
            print(f"== quick: tiny synthetic set ({rc.n_scenes} scenes) -> {data}")
            make_data(data, int(rc.n_scenes), int(rc.max_drugs))
        models = work / "models"
        if not (models / "iaffga.json").is_file():
            print(f"== quick: tiny untrained models -> {models}")
            make_models(models)
        with open_dict(cfg):
            cfg.report.data_root = str(data)
            cfg.report.models_dir = str(models)
        return paper.run(cfg)
    finally:
        if not rc.work_dir:
            shutil.rmtree(work, ignore_errors=True)
