"""Export parity: a YOLO-EASB checkpoint exported with ``training.export`` runs in onnxruntime with the same
outputs as torch (to 1e-3) on random and drawn inputs, and ``inference.Segmenter`` reproduces the torch path;
for both heads (``model.net.head=anchor|anchor_free``)."""

import json

import cv2
import lightning as L
import numpy as np
import onnxruntime as ort
import pytest
import torch

from inference.segmentation_post import assemble_masks, letterbox, non_max_suppression, scale_boxes
from inference.segmenter import Segmenter
from training.export import export
from training.segmentation import SegmentationModule

INPUT_HW = (128, 160)


def drawn_scene(h=240, w=320, seed=0) -> np.ndarray:
    """A drug-tray-like RGB image: boxes and bottles of flat colours with stripes and text on a light tray."""
    rng = np.random.default_rng(seed)
    img = np.full((h, w, 3), (205, 200, 190), np.uint8)
    for _ in range(6):
        c = tuple(int(v) for v in rng.integers(30, 255, 3))
        x, y = int(rng.integers(10, w - 80)), int(rng.integers(10, h - 60))
        if rng.random() < 0.5:
            box = cv2.boxPoints(((x + 35, y + 25), (70, 40), float(rng.uniform(0, 180)))).astype(np.int32)
            cv2.fillPoly(img, [box], c)
            cv2.putText(img, "Amo", (x + 15, y + 30), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (255, 255, 255), 1)
        else:
            cv2.circle(img, (x + 20, y + 20), 18, c, -1)
            cv2.circle(img, (x + 20, y + 20), 8, (250, 250, 250), 2)
    return img


@pytest.fixture(scope="module", params=["anchor", "anchor_free"])
def exported(tmp_path_factory, request):
    torch.manual_seed(0)
    module = SegmentationModule(
        net={"scale": "n", "spp": "e_a_sppfcspc", "neck": "bifpnc", "head": request.param},
        imgsz=160,
        export_size=INPUT_HW,
    )
    ema = module.ema_model
    with torch.no_grad():  # non-trivial BN statistics, so the check does not run on an identity-like net
        for m in ema.modules():
            if isinstance(m, torch.nn.BatchNorm2d):
                m.running_mean.normal_(0, 0.2)
                m.running_var.uniform_(0.5, 1.5)
                m.weight.uniform_(0.5, 1.5)
    d = tmp_path_factory.mktemp("seg_export")
    ckpt = d / "best.ckpt"
    module.on_save_checkpoint(state := {})
    state.update(
        state_dict=module.state_dict(),
        hyper_parameters=dict(module.hparams),
        **{"pytorch-lightning_version": L.__version__},
    )
    torch.save(state, ckpt)
    onnx_path = export(ckpt, d / "models", name="yolo_easb_n")
    return ema.eval(), onnx_path


def _torch(model, x: np.ndarray):
    with torch.no_grad():
        pred, proto = model(torch.from_numpy(x))
    return pred.numpy(), proto.numpy()


def _ort(onnx_path, x: np.ndarray):
    sess = ort.InferenceSession(str(onnx_path), providers=["CPUExecutionProvider"])
    return sess.run(["pred", "proto"], {"images": x})


def test_card_describes_the_contract(exported):
    _, onnx_path = exported
    card = json.loads(onnx_path.with_suffix(".json").read_text())
    assert len(card["classes"]) == 10 and card["input_size"] == list(INPUT_HW)
    anchor = card["head"] == "anchor"
    assert card["strides"] == [8, 16, 32]
    assert np.array(card["anchors"]).shape == (3, 3, 2) if anchor else card["anchors"] == []
    assert card["nm"] == 32 and card["objectness"] is anchor
    sess = ort.InferenceSession(str(onnx_path), providers=["CPUExecutionProvider"])
    assert [i.name for i in sess.get_inputs()] == ["images"]
    assert {o.name for o in sess.get_outputs()} == {"pred", "proto"}


@pytest.mark.parametrize("kind", ["random", "drawn"])
def test_onnxruntime_matches_torch(exported, kind):
    model, onnx_path = exported
    if kind == "random":
        x = np.random.default_rng(1).uniform(0, 1, (1, 3, *INPUT_HW)).astype(np.float32)
    else:
        img, _, _ = letterbox(drawn_scene(), INPUT_HW)
        x = np.ascontiguousarray(img.transpose(2, 0, 1)[None], dtype=np.float32) / 255.0
    (tp, tq), (op, oq) = _torch(model, x), _ort(onnx_path, x)
    na, k = (3, 5) if model.objectness else (1, 4)  # cells per grid point, columns before the class scores
    n = sum(na * (INPUT_HW[0] // s) * (INPUT_HW[1] // s) for s in (8, 16, 32))
    assert tp.shape == op.shape == (1, n, k + 10 + 32)
    assert tq.shape == oq.shape == (1, 32, INPUT_HW[0] // 4, INPUT_HW[1] // 4)
    np.testing.assert_allclose(op, tp, rtol=1e-3, atol=1e-3)
    np.testing.assert_allclose(oq, tq, rtol=1e-3, atol=1e-3)


def test_segmenter_reproduces_the_torch_path(exported):
    model, onnx_path = exported
    rgb = drawn_scene(seed=2)
    seg = Segmenter.from_card(onnx_path, conf=0.001, iou=0.6, max_det=60, threads=1)
    dets = seg(rgb)
    img, ratio, pad = letterbox(rgb, INPUT_HW)
    x = np.ascontiguousarray(img.transpose(2, 0, 1)[None], dtype=np.float32) / 255.0
    pred, proto = _torch(model, x)
    ref = non_max_suppression(pred, 0.001, 0.6, 60, objectness=model.objectness)[0]
    assert len(dets) == len(ref) > 0
    ref_boxes = scale_boxes(ref[:, :4], ratio, pad, rgb.shape[:2])
    ref_masks = assemble_masks(proto[0], ref[:, 6:], ref[:, :4], INPUT_HW, rgb.shape[:2], ratio, pad)
    # near-tied scores of an untrained net may swap places: pair each torch detection with its ONNX twin
    dist = np.abs(dets.boxes[:, None] - ref_boxes[None]).max(-1) + np.abs(
        dets.scores[:, None] - ref[None, :, 4]
    )
    twin = dist.argmin(0)
    assert sorted(twin.tolist()) == list(range(len(ref)))
    np.testing.assert_allclose(dets.boxes[twin], ref_boxes, atol=0.05)
    np.testing.assert_allclose(dets.scores[twin], ref[:, 4], atol=1e-3)
    np.testing.assert_array_equal(dets.class_ids[twin], ref[:, 5].astype(int))
    assert dets.masks.shape == ref_masks.shape == (len(ref), *rgb.shape[:2])
    assert (dets.masks[twin] != ref_masks).mean() < 1e-3
    assert dets.class_names == [seg.class_names[c] for c in dets.class_ids]
