"""Letterbox geometry and mask assembly of inference.segmentation_post."""

import cv2
import numpy as np
import pytest

from inference.segmentation_post import assemble_masks, draw_detections, letterbox, scale_boxes


@pytest.mark.parametrize(
    "shape, new, auto, out_shape, pad",
    [
        ((480, 640), 640, False, (640, 640), (0, 80)),
        ((480, 640), 640, True, (480, 640), (0, 0)),
        ((480, 640), 320, False, (320, 320), (0, 40)),
        ((480, 640), 320, True, (256, 320), (0, 8)),
        ((640, 480), (320, 320), False, (320, 320), (40, 0)),
    ],
)
def test_letterbox_shapes_and_padding(shape, new, auto, out_shape, pad):
    img = np.full((*shape, 3), 200, np.uint8)
    out, ratio, p = letterbox(img, new, auto=auto)
    assert out.shape == (*out_shape, 3)
    assert p == pad
    assert ratio[0] == pytest.approx(ratio[1], rel=1e-2)
    if pad[1]:
        assert (out[: pad[1] - 1] == 114).all() and (out[pad[1] + 1 : out_shape[0] - pad[1] - 1] == 200).all()


def test_letterbox_maps_points_and_scale_boxes_inverts_it():
    img = np.zeros((480, 640, 3), np.uint8)
    cv2.rectangle(img, (100, 50), (299, 149), (255, 255, 255), -1)
    out, ratio, pad = letterbox(img, 320)
    ys, xs = np.nonzero(out[..., 0] > 127)
    box_in = np.array([[xs.min(), ys.min(), xs.max() + 1, ys.max() + 1]], np.float32)
    np.testing.assert_allclose(
        box_in[0], [100 * ratio[0], 50 * ratio[1] + pad[1], 300 * ratio[0], 150 * ratio[1] + pad[1]], atol=1
    )
    np.testing.assert_allclose(scale_boxes(box_in, ratio, pad, (480, 640))[0], [100, 50, 300, 150], atol=2)


def _rect_proto(input_shape, rect_in, nm=32, stride=4):
    """A proto whose channel 0 is +8 inside rect_in (input pixels, xyxy) and -8 elsewhere."""
    h, w = input_shape[0] // stride, input_shape[1] // stride
    proto = np.random.default_rng(0).normal(0, 0.1, (nm, h, w)).astype(np.float32)
    ch0 = np.full((h, w), -8.0, np.float32)
    x1, y1, x2, y2 = (int(v / stride) for v in rect_in)
    ch0[y1:y2, x1:x2] = 8.0
    proto[0] = ch0
    return proto


def _iou(a, b):
    return (a & b).sum() / max((a | b).sum(), 1)


def test_assemble_masks_recovers_a_rectangle_in_original_pixels():
    orig = (480, 640)
    img = np.zeros((*orig, 3), np.uint8)
    lb, ratio, pad = letterbox(img, 320)
    rect_orig = np.array([120, 80, 360, 280], float)  # xyxy in original pixels
    rect_in = rect_orig * ratio[0] + [pad[0], pad[1], pad[0], pad[1]]
    proto = _rect_proto(lb.shape[:2], rect_in)
    coeffs = np.zeros((2, 32), np.float32)
    coeffs[:, 0] = 1.0
    big = np.array([[0, 0, 320, 320], rect_in - [0, 0, 30, 30]], np.float32)  # 2nd box cuts the rectangle
    masks = assemble_masks(proto, coeffs, big, lb.shape[:2], orig, ratio, pad)
    assert masks.shape == (2, *orig) and masks.dtype == bool
    truth = np.zeros(orig, bool)
    truth[80:280, 120:360] = True
    assert _iou(masks[0], truth) > 0.97
    cut = scale_boxes(big[1:], ratio, pad, orig)[0]
    assert not masks[1][:, int(np.ceil(cut[2])) :].any() and not masks[1][int(np.ceil(cut[3])) :].any()
    assert masks[1].sum() < masks[0].sum()


def test_assemble_masks_agrees_with_full_resolution_reference():
    rng = np.random.default_rng(3)
    orig = (480, 640)
    lb, ratio, pad = letterbox(np.zeros((*orig, 3), np.uint8), 320)
    proto = rng.normal(0, 1, (32, 80, 80)).astype(np.float32)
    proto = np.stack([cv2.GaussianBlur(p, (0, 0), 3) * 6 for p in proto])  # smooth, blobby masks
    coeffs = rng.normal(0, 1, (5, 32)).astype(np.float32)
    xy = rng.uniform(0, 220, (5, 2))
    boxes = np.concatenate([xy, xy + rng.uniform(30, 100, (5, 2))], 1).astype(np.float32)
    got = assemble_masks(proto, coeffs, boxes, lb.shape[:2], orig, ratio, pad)
    # reference: sigmoid -> upsample to input -> crop padding -> resize to original -> crop box -> > 0.5
    probs = 1 / (1 + np.exp(-(coeffs @ proto.reshape(32, -1)).reshape(5, 80, 80)))
    top, left = int(pad[1]), int(pad[0])
    ob = scale_boxes(boxes, ratio, pad, orig)
    for k in range(5):
        up = cv2.resize(probs[k], (320, 320), interpolation=cv2.INTER_LINEAR)
        up = up[top : 320 - top, left : 320 - left]
        ref = cv2.resize(up, (orig[1], orig[0]), interpolation=cv2.INTER_LINEAR) > 0.5
        yy, xx = np.mgrid[: orig[0], : orig[1]]
        ref &= (xx >= ob[k, 0]) & (xx < ob[k, 2]) & (yy >= ob[k, 1]) & (yy < ob[k, 3])
        if ref.sum() > 200:
            assert _iou(got[k], ref) > 0.95, k


def test_assemble_masks_empty_and_bad_coeffs():
    proto = np.zeros((32, 40, 40), np.float32)
    assert assemble_masks(
        proto, np.zeros((0, 32)), np.zeros((0, 4)), (160, 160), (120, 160), (1, 1), (0, 20)
    ).shape == (0, 120, 160)
    with pytest.raises(ValueError, match="coeffs"):
        assemble_masks(proto, np.zeros((1, 16)), np.zeros((1, 4)), (160, 160), (120, 160), (1, 1), (0, 20))


def test_draw_detections_tints_mask_pixels_only():
    rgb = np.full((60, 80, 3), 100, np.uint8)
    mask = np.zeros((1, 60, 80), bool)
    mask[0, 20:40, 20:50] = True
    out = draw_detections(
        rgb, np.array([[20, 20, 50, 40.0]]), np.array([0.9]), np.array([1]), mask, ["a", "b"]
    )
    assert out.shape == rgb.shape and (out[30, 35] != 100).any() and (out[55, 75] == 100).all()


def test_segmenter_names_a_missing_or_bad_model_card(tmp_path):
    from datasets.errors import DataError
    from inference.segmenter import Segmenter

    with pytest.raises(DataError, match=r"model card .*x\.json not found; export the model"):
        Segmenter.from_card(tmp_path / "x.onnx")
    (tmp_path / "y.json").write_text("{not json")
    with pytest.raises(DataError, match=r"y\.json: malformed JSON"):
        Segmenter.from_card(tmp_path / "y.json")
    (tmp_path / "z.json").write_text('{"classes": []}')
    with pytest.raises(DataError, match="'classes' must be the list of class names"):
        Segmenter.from_card(tmp_path / "z.json")
