"""evaluation.coco_eval: pycocotools mask AP per class, greedy IoU-0.5 matching, precision/recall."""

import os
from pathlib import Path

import numpy as np
import pytest

from datasets._masks import masks_to_boxes
from datasets.coco import predictions_to_coco, to_coco
from datasets.labelme import LabelmeSample
from evaluation.coco_eval import evaluate as _evaluate
from evaluation.coco_eval import match_predictions

H, W = 60, 80
NAMES = ["a", "b", "c"]


def rect(x1, y1, x2, y2) -> np.ndarray:
    m = np.zeros((H, W), bool)
    m[y1:y2, x1:x2] = True
    return m


def image(image_id, gt, gt_cls, pred=(), pred_cls=(), scores=()):
    masks = np.array(gt, bool).reshape(-1, H, W)
    sample = LabelmeSample(
        json_path=Path(f"img{image_id}.json"),
        image=None,
        masks=masks,
        class_ids=np.array(gt_cls, np.int64),
        labels=[NAMES[c] for c in gt_cls],
        group_ids=list(range(len(gt_cls))),
        boxes=masks_to_boxes(masks),
        height=H,
        width=W,
    )
    pred = np.array(pred, bool).reshape(-1, H, W)
    return (
        image_id,
        sample,
        predictions_to_coco(image_id, pred, np.array(scores), np.array(pred_cls, np.int64)),
    )


def coco(images):
    gt = to_coco([s for _, s, _ in images], NAMES, [i for i, _, _ in images])
    return gt, [r for _, _, res in images for r in res]


def evaluate(images, names, **kw):
    return _evaluate(*coco(images), names, **kw)


def test_perfect_predictions_score_one():
    gts = [rect(0, 0, 20, 20), rect(30, 10, 60, 40), rect(5, 40, 25, 58)]
    images = [
        image(1, gts, [0, 1, 2], gts, [0, 1, 2], [0.9, 0.8, 0.7]),
        image(2, gts[:1], [0], gts[:1], [0], [0.95]),
    ]
    m = evaluate(images, NAMES, pr_conf=0.25)
    assert m["map50"] == pytest.approx(1.0) and m["map"] == pytest.approx(1.0)
    assert m["per_class_map50"] == pytest.approx([1.0, 1.0, 1.0])
    assert m["precision"] == pytest.approx(1.0) and m["recall"] == pytest.approx(1.0)
    assert m["n_gt"] == [2, 1, 1]


def test_known_average_precision_and_pr_at_confidence():
    # class 0: two GT; predictions TP (0.9), FP (0.8, off target), TP (0.7).
    g1, g2 = rect(0, 0, 20, 20), rect(40, 20, 70, 50)
    preds = [g1, rect(20, 50, 30, 60), g2]
    m = evaluate([image(1, [g1, g2], [0, 0], preds, [0, 0, 0], [0.9, 0.8, 0.7])], NAMES, pr_conf=0.75)
    # COCO 101-point interpolated AP: precision 1 up to recall 0.5 (51 points), 2/3 above it (50 points)
    assert m["per_class_map50"][0] == pytest.approx((51 + 50 * 2 / 3) / 101, abs=1e-4)
    assert np.isnan(m["per_class_map50"][1]) and np.isnan(m["per_class_map50"][2])  # no ground truth
    assert m["map50"] == pytest.approx(m["per_class_map50"][0], abs=1e-4)
    assert m["precision"] == pytest.approx(0.5) and m["recall"] == pytest.approx(0.5)
    low = evaluate([image(1, [g1, g2], [0, 0], preds, [0, 0, 0], [0.9, 0.8, 0.7])], NAMES, pr_conf=0.5)
    assert low["precision"] == pytest.approx(2 / 3) and low["recall"] == pytest.approx(1.0)


def test_map50_95_is_lower_for_loose_masks_and_wrong_class_never_matches():
    g = rect(10, 10, 50, 50)  # 40x40
    loose = rect(10, 10, 50, 60)  # IoU 0.8: a TP at 0.5..0.8, a miss above
    m = evaluate([image(1, [g], [1], [loose], [1], [0.9])], NAMES)
    assert m["per_class_map50"][1] == pytest.approx(1.0)
    assert m["per_class_map"][1] == pytest.approx(7 / 10, abs=1e-3)  # thresholds .50 .. .80 pass
    wrong = evaluate([image(1, [g], [1], [g], [2], [0.9])], NAMES)
    assert wrong["per_class_map50"][1] == 0.0 and wrong["recall"] == 0.0


def test_greedy_matching_counts_duplicates_as_false_positives():
    g = rect(10, 10, 40, 40)
    near = rect(11, 10, 40, 40)
    scores, classes, tp = match_predictions(*coco([image(1, [g], [0], [near, g], [0, 0], [0.6, 0.9])]))
    np.testing.assert_array_equal(scores, np.array([0.9, 0.6], np.float32))
    np.testing.assert_array_equal(tp, [True, False])
    assert classes.tolist() == [0, 0]


def test_best_f1_confidence_picks_a_threshold_above_false_positives():
    g1, g2 = rect(0, 0, 20, 20), rect(40, 20, 70, 50)
    fps = [rect(20 + i, 50, 30 + i, 60) for i in range(4)]
    im = image(1, [g1, g2], [0, 0], [g1, g2, *fps], [0] * 6, [0.9, 0.85, 0.3, 0.2, 0.1, 0.05])
    m = evaluate([im], NAMES, pr_conf="best_f1")
    assert 0.3 < m["conf"] <= 0.85
    assert m["precision"] == pytest.approx(1.0) and m["recall"] == pytest.approx(1.0)


def test_no_predictions_gives_zero_not_an_error():
    m = evaluate([image(1, [rect(0, 0, 10, 10)], [0])], NAMES)
    assert m["map50"] == 0.0 and m["precision"] == 0.0 and m["recall"] == 0.0


def _scene_folder(root: Path, n: int = 3) -> Path:
    """Synthetic-layout scenes: root/<id>/{rgb.png, <id>.json} (LabelMe polygons) and splits/*.txt."""
    import json

    import cv2

    rng = np.random.default_rng(0)
    ids = [f"scene_{i:06d}" for i in range(n)]
    for sid in ids:
        (root / sid).mkdir(parents=True)
        img = np.full((240, 320, 3), 200, np.uint8)
        shapes = []
        for k in range(3):
            x, y = int(rng.integers(10, 220)), int(rng.integers(10, 150))
            w, h = int(rng.integers(30, 80)), int(rng.integers(30, 70))
            cls = int(rng.integers(0, 10))
            cv2.rectangle(
                img, (x, y), (x + w - 1, y + h - 1), tuple(int(v) for v in rng.integers(0, 255, 3)), -1
            )
            pts = [[x, y], [x + w - 1, y], [x + w - 1, y + h - 1], [x, y + h - 1]]
            name = ["Yun", "Amo", "Yin", "Lia", "Ban", "Hyd", "Niu", "Ory", "VE", "Cel"][cls]
            shapes.append({"label": name, "points": pts, "group_id": k, "shape_type": "polygon", "flags": {}})
        cv2.imwrite(str(root / sid / "rgb.png"), img[..., ::-1])
        label = {"version": "6.3.1", "flags": {}, "shapes": shapes, "imagePath": "rgb.png", "imageData": None}
        label.update(imageHeight=240, imageWidth=320)
        (root / sid / f"{sid}.json").write_text(json.dumps(label))
    (root / "splits").mkdir()
    for split in ("train", "val", "test"):
        (root / "splits" / f"{split}.txt").write_text("\n".join(ids) + "\n")
    return root


def test_report_runs_end_to_end_from_a_checkpoint(tmp_path):
    """checkpoint -> ONNX at the training imgsz -> Segmenter -> COCOeval -> Markdown in the paper's layout."""
    import json

    import lightning as L
    import torch
    from hydra import compose, initialize_config_dir

    from evaluation.reports.segmentation import run
    from training.segmentation import SegmentationModule

    torch.manual_seed(0)
    module = SegmentationModule(net={"scale": "n", "spp": "sppf", "neck": "fpn_pan"}, imgsz=160)
    module.on_save_checkpoint(state := {})
    state.update(state_dict=module.state_dict(), hyper_parameters=dict(module.hparams))
    state["pytorch-lightning_version"] = L.__version__
    (tmp_path / "run" / "checkpoints").mkdir(parents=True)
    ckpt = tmp_path / "run" / "checkpoints" / "best-000.ckpt"
    torch.save(state, ckpt)
    data = _scene_folder(tmp_path / "data")
    conf_dir = str(Path(__file__).resolve().parents[1] / "conf")
    with initialize_config_dir(config_dir=conf_dir, version_base="1.3"):
        cfg = compose(
            "eval",
            [
                f"checkpoint={ckpt}",
                f"report_dir={tmp_path / 'report'}",
                f"report.data_root={data}",
                "report.overlays=2",
                "report.max_det=100",
            ],
        )
    md = run(cfg)
    text = md.read_text()
    assert (
        "| Models | Yun | Amo | Yin | Lia | Ban | Hyd | Niu | Ory | VE | Cel | Precision/% | Recall/% |"
        in text
    )
    assert "| YOLOv5 (n) |" in text and "Mask mAP50-95/% per class" in text
    card = json.loads((tmp_path / "report" / "models" / "run_best-000.json").read_text())
    assert card["input_size"] == [160, 160]  # the square letterbox at the training imgsz 160 (what training tested at)
    metrics = json.loads((tmp_path / "report" / "metrics.json").read_text())["rows"][0]
    assert metrics["n_images"] == 3 and sum(metrics["n_gt"]) == 9
    assert 0.0 <= metrics["map50"] <= 1.0 and metrics["map"] <= metrics["map50"] + 1e-9
    assert (tmp_path / "report" / "overlays.png").stat().st_size > 1000
    assert (tmp_path / "report" / "overlays.rrd").stat().st_size > 1000


def test_ablation_variants_compose_to_the_four_architectures(tmp_path):
    from omegaconf import OmegaConf

    from evaluation.reports.seg_ablation import CONF_DIR, VARIANT_NAMES, compose_train_cfg

    variants = OmegaConf.load(CONF_DIR / "report" / "seg_ablation.yaml").variants
    assert list(variants) == ["YOLOv5", "YOLOv5+E-A-SPPFCSPC", "YOLOv5+BiFPNC", "YOLO-EASB"]
    for name, overrides in variants.items():
        cfg = compose_train_cfg([*overrides, "experiment=seg_cpu", "seed=1"], tmp_path)
        assert VARIANT_NAMES[(cfg.model.net.spp, cfg.model.net.neck)] == name
        assert cfg.seed == 1 and cfg.hydra.runtime.output_dir == str(tmp_path)


def test_ablation_aggregates_seeds_and_reports_the_measured_order(tmp_path):
    from omegaconf import OmegaConf

    from evaluation.reports.seg_ablation import aggregate, finished_runs, ordering_note, render

    def row(seed, m50):
        return {"seed": seed, "map50": m50, "map": m50 / 2, "precision": 0.9, "recall": 0.8,
                "per_class_map50": [m50] * 10, "class_names": ["Yun", "Amo", "Yin", "Lia", "Ban", "Hyd", "Niu", "Ory", "VE", "Cel"]}  # fmt: skip

    per_run = {
        "YOLOv5": [row(0, 0.80), row(1, 0.82)],
        "YOLOv5+E-A-SPPFCSPC": [row(0, 0.70), row(1, 0.72)],
        "YOLOv5+BiFPNC": [row(0, 0.81), row(1, 0.81)],
        "YOLO-EASB": [row(0, 0.90), row(1, 0.86)],
    }
    agg = aggregate(per_run)
    assert agg["YOLOv5"]["map50"]["mean"] == pytest.approx(0.81)
    assert agg["YOLO-EASB"]["map50"]["sd"] == pytest.approx(np.std([0.90, 0.86], ddof=1))
    note = ordering_note(agg)
    assert "YOLO-EASB (88.0) > YOLOv5+BiFPNC (81.0) > YOLOv5 (81.0) > YOLOv5+E-A-SPPFCSPC (71.0)" in note
    assert "tied" in note and "YOLOv5+BiFPNC = YOLOv5" in note  # 0.81 vs 0.81: no order claimed
    assert "YOLOv5+E-A-SPPFCSPC vs YOLOv5: -10.0 mAP50 points, more than twice" in note
    tied = aggregate({n: [row(0, 0.0), row(1, 0.0)] for n in per_run})
    assert "not shown" in ordering_note(tied) and "matches" not in ordering_note(tied)
    assert "does **not** match it (YOLOv5+BiFPNC > YOLOv5+E-A-SPPFCSPC, YOLOv5 > YOLOv5+E-A-SPPFCSPC)" in note
    rc = OmegaConf.create({"seeds": [0, 1], "eval": {"split": "test", "data_root": "d", "pr_conf": 0.25}})
    md = render(agg, rc, ["experiment=seg_cpu"], 60)
    assert "| YOLO-EASB | 88.0 ± 2.8 |" in md
    # a Hydra multirun folder is read by the architecture in each run's config
    for i, (spp, neck, seed) in enumerate(
        [("sppf", "bifpnc", 0), ("e_a_sppfcspc", "bifpnc", 1), ("sppfcspc", "fpn_pan", 0)]
    ):
        (tmp_path / str(i) / ".hydra").mkdir(parents=True)
        OmegaConf.save(
            {"seed": seed, "model": {"net": {"spp": spp, "neck": neck}}},
            tmp_path / str(i) / ".hydra" / "config.yaml",
        )
    runs = finished_runs(tmp_path)
    assert [(n, s) for n, s, _ in runs] == [
        ("YOLOv5+BiFPNC", 0),
        ("YOLO-EASB", 1),
    ]  # plain SPPFCSPC: not a row


def test_the_confusion_matrix_counts_mistaken_and_missed_instances():
    """scripts/seg_confusion.py: each true instance goes to the class of the detection overlapping it most."""
    import importlib.util
    from types import SimpleNamespace

    from inference.segmenter import Detections

    script = Path(__file__).resolve().parents[1] / "scripts" / "seg_confusion.py"
    spec = importlib.util.spec_from_file_location("seg_confusion", script)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    masks = np.zeros((3, 20, 20), bool)
    masks[0, :5, :5] = masks[1, 10:15, 10:15] = masks[2, 15:, :3] = True
    sample = SimpleNamespace(image=np.zeros((20, 20, 3), np.uint8), masks=masks, class_ids=np.array([0, 1, 1]))

    class Seg:
        class_names = ["A", "B"]

        def __call__(self, rgb):
            pred = np.zeros((2, 20, 20), bool)
            pred[0, :5, :5] = True  # A, right
            pred[1, 10:15, 10:14] = True  # the first B taken for an A (IoU 0.8)
            return Detections(np.zeros((2, 4), np.float32), np.array([0.9, 0.3], np.float32),
                              np.array([0, 0]), ["A", "A"], pred)  # fmt: skip

    counts = mod.confusion(Seg(), [sample], conf=0.25, iou=0.5)
    assert counts.tolist() == [[1, 0, 0], [1, 0, 1]]  # the second B: no detection on it -> missed
    assert "| B | 1 | **0** | 1 | 0.0% |" in mod.table(counts, ["A", "B"])


def test_ablation_only_trains_the_named_rows_and_rejects_unknown_names(tmp_path, monkeypatch):
    from hydra import compose, initialize_config_dir

    from datasets.errors import ConfigError
    from evaluation.reports import seg_ablation

    with initialize_config_dir(config_dir=str(seg_ablation.CONF_DIR), version_base=None):
        def cfg(only):
            return compose("eval", overrides=["report=seg_ablation", f"report_dir={tmp_path}", f"report.only={only}",
                                            f"report.eval.data_root={tmp_path}"])

        with pytest.raises(ConfigError, match=r"^report\.only: \['YOLOv5\+BiFP'\] not among"):
            seg_ablation.run(cfg("['YOLOv5+BiFP']"))

        class Trained(Exception):
            pass

        def train_run(overrides, run_dir):
            raise Trained(run_dir.name)

        monkeypatch.setattr(seg_ablation, "load_split", lambda rc, names: ([object()], []))
        monkeypatch.setattr(seg_ablation, "train_run", train_run)
        with pytest.raises(Trained, match="^yolo_easb_s0$"):
            seg_ablation.run(cfg("['YOLO-EASB']"))
        with pytest.raises(Trained, match="^yolov5_s0$"):
            seg_ablation.run(cfg("null"))


def test_ablation_skips_a_run_another_live_process_holds_and_releases_its_own(tmp_path, monkeypatch):
    import subprocess

    from hydra import compose, initialize_config_dir

    from evaluation.reports import seg_ablation

    class Trained(Exception):
        pass

    def train_run(overrides, run_dir):
        assert (run_dir / ".lock").read_text() == str(os.getpid())  # held while it trains
        raise Trained(run_dir.name)

    monkeypatch.setattr(seg_ablation, "load_split", lambda rc, names: ([object()], []))
    monkeypatch.setattr(seg_ablation, "train_run", train_run)
    held = tmp_path / "runs" / "yolov5_s0"
    held.mkdir(parents=True)
    holder = subprocess.Popen(["sleep", "60"])
    try:
        (held / ".lock").write_text(str(holder.pid))
        with initialize_config_dir(config_dir=str(seg_ablation.CONF_DIR), version_base=None):
            cfg = compose("eval", overrides=["report=seg_ablation", f"report_dir={tmp_path}",
                                             f"report.eval.data_root={tmp_path}", "report.seeds=[0]"])
            with pytest.raises(Trained, match="^yolov5_e_a_sppfcspc_s0$"):  # the held first row is skipped
                seg_ablation.run(cfg)
    finally:
        holder.kill()
        holder.wait()
    assert (held / ".lock").read_text() == str(holder.pid)  # not ours: left alone
    assert not (tmp_path / "runs" / "yolov5_e_a_sppfcspc_s0" / ".lock").exists()  # ours: released on the way out
