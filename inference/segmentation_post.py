"""YOLOv5-seg post-processing on numpy/OpenCV: letterbox, class-aware NMS and mask assembly.

The network (exported ONNX) sees a letterboxed RGB image and returns
``pred`` (B, N, 5 + nc + nm): decoded xywh in input pixels, objectness and class probabilities
(both already sigmoid), and nm raw mask coefficients; and ``proto`` (B, nm, H/4, W/4).
The anchor-free head (model card ``"objectness": false``) returns ``pred`` (B, N, 4 + nc + nm), the same
without the objectness column: the class probability is the score (``non_max_suppression(objectness=False)``).
Nothing here imports torch.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

MAX_WH = 7680  # class offset for class-aware NMS: larger than any box coordinate
MAX_NMS = 30000  # candidates kept (by score) before NMS

VAL_CONF, VAL_IOU, VAL_MAX_DET = 0.001, 0.6, 300  # YOLOv5 validation thresholds
PRED_CONF, PRED_IOU = 0.25, 0.45  # YOLOv5 prediction thresholds


def letterbox(
    image: np.ndarray,
    new_shape: int | tuple[int, int] = 640,
    stride: int = 32,
    auto: bool = False,
    color: tuple[int, int, int] = (114, 114, 114),
) -> tuple[np.ndarray, tuple[float, float], tuple[float, float]]:
    """Resize keeping the aspect ratio and pad to ``new_shape`` (h, w), YOLOv5 style.

    ``auto=True`` pads only to the next multiple of ``stride`` (rectangular inference, for a model
    with dynamic input size). Returns the image, ``ratio`` (rw, rh) and ``pad`` (left, top) in pixels,
    so that ``x_input = x_orig * rw + pad_left``.
    """
    if image.ndim != 3:
        raise ValueError(f"letterbox expects an HxWxC image, got shape {image.shape}")
    h0, w0 = image.shape[:2]
    new_h, new_w = (new_shape, new_shape) if isinstance(new_shape, int) else tuple(new_shape)
    r = min(new_h / h0, new_w / w0)
    unpad_w, unpad_h = round(w0 * r), round(h0 * r)
    dw, dh = new_w - unpad_w, new_h - unpad_h
    if auto:
        dw, dh = dw % stride, dh % stride
    dw, dh = dw / 2, dh / 2
    if (unpad_w, unpad_h) != (w0, h0):
        image = cv2.resize(image, (unpad_w, unpad_h), interpolation=cv2.INTER_LINEAR)
    top, bottom = round(dh - 0.1), round(dh + 0.1)
    left, right = round(dw - 0.1), round(dw + 0.1)
    image = cv2.copyMakeBorder(image, top, bottom, left, right, cv2.BORDER_CONSTANT, value=color)
    return image, (unpad_w / w0, unpad_h / h0), (float(left), float(top))


def xywh2xyxy(xywh: np.ndarray) -> np.ndarray:
    """(…, 4) centre x, centre y, width, height -> x1, y1, x2, y2."""
    xy, half = xywh[..., :2], xywh[..., 2:4] / 2
    return np.concatenate([xy - half, xy + half], axis=-1)


def box_iou(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Pairwise IoU of xyxy boxes: (n, 4), (m, 4) -> (n, m)."""
    lt = np.maximum(a[:, None, :2], b[None, :, :2])
    rb = np.minimum(a[:, None, 2:], b[None, :, 2:])
    inter = np.clip(rb - lt, 0, None).prod(-1)
    area_a = (a[:, 2:] - a[:, :2]).clip(0).prod(-1)
    area_b = (b[:, 2:] - b[:, :2]).clip(0).prod(-1)
    return inter / (area_a[:, None] + area_b[None, :] - inter + 1e-12)


def nms_opencv(boxes: np.ndarray, scores: np.ndarray, iou_thres: float) -> np.ndarray:
    """Greedy NMS with ``cv2.dnn.NMSBoxes`` on xyxy boxes; returns kept indices by descending score.

    OpenCV drops scores <= 0 (its score threshold must be >= 0); callers pass scores > conf_thres >= 0.
    """
    if len(boxes) == 0:
        return np.zeros(0, dtype=np.int64)
    xywh = np.concatenate([boxes[:, :2], boxes[:, 2:] - boxes[:, :2]], axis=1).astype(np.float64)
    keep = cv2.dnn.NMSBoxes(xywh, scores.astype(np.float32), 0.0, float(iou_thres))
    return np.asarray(keep, dtype=np.int64).reshape(-1)


def nms_numpy(boxes: np.ndarray, scores: np.ndarray, iou_thres: float) -> np.ndarray:
    """Greedy NMS, vectorised per kept box (one row of IoUs per step); same result as ``nms_opencv``."""
    order = np.argsort(-scores, kind="stable")
    x1, y1, x2, y2 = boxes[:, 0], boxes[:, 1], boxes[:, 2], boxes[:, 3]
    areas = (x2 - x1).clip(0) * (y2 - y1).clip(0)
    keep = []
    while order.size:
        i = order[0]
        keep.append(i)
        rest = order[1:]
        w = (np.minimum(x2[i], x2[rest]) - np.maximum(x1[i], x1[rest])).clip(0)
        h = (np.minimum(y2[i], y2[rest]) - np.maximum(y1[i], y1[rest])).clip(0)
        inter = w * h
        iou = inter / (areas[i] + areas[rest] - inter + 1e-12)
        order = rest[iou <= iou_thres]
    return np.asarray(keep, dtype=np.int64)


NMS_BACKENDS = {"opencv": nms_opencv, "numpy": nms_numpy}


def non_max_suppression(
    pred: np.ndarray,
    conf_thres: float = VAL_CONF,
    iou_thres: float = VAL_IOU,
    max_det: int = VAL_MAX_DET,
    classes: list[int] | None = None,
    agnostic: bool = False,
    multi_label: bool = False,
    nm: int = 32,
    backend: str = "opencv",
    objectness: bool = True,
) -> list[np.ndarray]:
    """Filter decoded YOLOv5-seg output ``pred`` (B, N, 5 + nc + nm) into per-image detections.

    ``objectness=False``: anchor-free output (B, N, 4 + nc + nm), score = cls.
    score = obj × cls; candidates with obj and score above ``conf_thres`` go through greedy NMS per
    class (boxes offset by class × MAX_WH) unless ``agnostic``. ``multi_label`` keeps every class
    above threshold for a box (as YOLOv5 validation does), otherwise the best class only.
    Returns, per image, an array (n, 6 + nm): x1, y1, x2, y2, score, class, mask coefficients;
    boxes in input pixels, sorted by descending score, at most ``max_det`` rows.
    """
    k = 5 if objectness else 4  # columns before the class scores
    if pred.ndim != 3:
        raise ValueError(f"pred must be (B, N, {k}+nc+nm), got shape {pred.shape}")
    nc = pred.shape[2] - k - nm
    if nc < 1:
        raise ValueError(f"pred has {pred.shape[2]} channels, too few for nm={nm} mask coefficients")
    nms = NMS_BACKENDS[backend]
    out = []
    for x in pred:
        if objectness:
            x = x[x[:, 4] > conf_thres]
            cls_scores = x[:, 5 : 5 + nc] * x[:, 4:5]
        else:
            x = x[x[:, 4 : 4 + nc].max(1) > conf_thres]
            cls_scores = x[:, 4 : 4 + nc]
        boxes = xywh2xyxy(x[:, :4])
        coeffs = x[:, k + nc :]
        if multi_label:
            i, j = np.nonzero(cls_scores > conf_thres)
            det = np.concatenate([boxes[i], cls_scores[i, j, None], j[:, None].astype(x.dtype), coeffs[i]], 1)
        else:
            j = cls_scores.argmax(1)
            conf = cls_scores[np.arange(len(j)), j]
            det = np.concatenate([boxes, conf[:, None], j[:, None].astype(x.dtype), coeffs], 1)[
                conf > conf_thres
            ]
        if classes is not None:
            det = det[np.isin(det[:, 5].astype(int), classes)]
        if len(det) > MAX_NMS:
            det = det[np.argsort(-det[:, 4], kind="stable")[:MAX_NMS]]
        offset = 0.0 if agnostic else det[:, 5:6] * MAX_WH
        keep = nms(det[:, :4] + offset, det[:, 4], iou_thres)[:max_det]
        out.append(det[keep].astype(np.float32))
    return out


def scale_boxes(
    boxes: np.ndarray, ratio: tuple[float, float], pad: tuple[float, float], orig_shape: tuple[int, int]
) -> np.ndarray:
    """Map xyxy boxes from letterboxed input pixels to original-image pixels (clipped)."""
    out = boxes.astype(np.float32).copy()
    out[:, [0, 2]] = (out[:, [0, 2]] - pad[0]) / ratio[0]
    out[:, [1, 3]] = (out[:, [1, 3]] - pad[1]) / ratio[1]
    out[:, [0, 2]] = out[:, [0, 2]].clip(0, orig_shape[1])
    out[:, [1, 3]] = out[:, [1, 3]].clip(0, orig_shape[0])
    return out


def assemble_masks(
    proto: np.ndarray,
    coeffs: np.ndarray,
    boxes_xyxy: np.ndarray,
    input_shape: tuple[int, int],
    orig_shape: tuple[int, int],
    ratio: tuple[float, float],
    pad: tuple[float, float],
    threshold: float = 0.5,
) -> np.ndarray:
    """Instance masks (n, H0, W0) bool in original-image pixels.

    mask = sigmoid(coeffs @ proto), sampled bilinearly at each original pixel's position in the
    letterboxed input (this removes the padding and undoes the resize in one interpolation, like
    upsampling to the input then ``scale_image``), cropped to the box, thresholded at ``threshold``.
    Only the box region of each mask is computed (coefficients x the proto window under the box) and
    interpolated, so cost grows with box area, not with n × H0 × W0.
    ``proto`` (nm, h, w); ``coeffs`` (n, nm); ``boxes_xyxy`` (n, 4) in input pixels.
    """
    h0, w0 = orig_shape
    n = len(coeffs)
    masks = np.zeros((n, h0, w0), dtype=bool)
    if n == 0:
        return masks
    nm, ph, pw = proto.shape
    if coeffs.shape[1] != nm:
        raise ValueError(f"coeffs have {coeffs.shape[1]} columns but proto has {nm} channels")
    sx, sy = input_shape[1] / pw, input_shape[0] / ph  # input pixels per proto pixel (4)
    proto = proto.astype(np.float32, copy=False)
    coeffs = coeffs.astype(np.float32, copy=False)
    boxes = scale_boxes(boxes_xyxy, ratio, pad, orig_shape)
    for k in range(n):
        x1, y1, x2, y2 = boxes[k]
        xs, ys = max(0, math.ceil(x1)), max(0, math.ceil(y1))  # pixels with x1 <= index < x2
        xe, ye = min(w0, math.ceil(x2)), min(h0, math.ceil(y2))
        if xe <= xs or ye <= ys:
            continue
        # destination pixel (u, v) of the crop is original pixel (xs + u, ys + v); its centre in
        # input pixels is (xs + u + 0.5) * rw + pad_left, in proto pixels that / sx - 0.5.
        tx = ((xs + 0.5) * ratio[0] + pad[0]) / sx - 0.5
        ty = ((ys + 0.5) * ratio[1] + pad[1]) / sy - 0.5
        # only the proto window the bilinear samples touch: floor(first) .. floor(last) + 1
        last_x, last_y = tx + (xe - xs - 1) * ratio[0] / sx, ty + (ye - ys - 1) * ratio[1] / sy
        px0, py0 = min(max(0, math.floor(tx)), pw - 1), min(max(0, math.floor(ty)), ph - 1)
        px1, py1 = (
            max(min(pw, math.floor(last_x) + 2), px0 + 1),
            max(min(ph, math.floor(last_y) + 2), py0 + 1),
        )
        window = proto[:, py0:py1, px0:px1]
        logits = np.einsum("c,chw->hw", coeffs[k], window)  # no BLAS threads for a few thousand pixels
        probs = 1.0 / (1.0 + np.exp(-np.clip(logits, -50, 50)))
        m = np.array([[ratio[0] / sx, 0.0, tx - px0], [0.0, ratio[1] / sy, ty - py0]])
        crop = cv2.warpAffine(
            probs,
            m,
            (xe - xs, ye - ys),
            flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
            borderMode=cv2.BORDER_REPLICATE,
        )
        masks[k, ys:ye, xs:xe] = crop > threshold
    return masks


def class_colors(n: int) -> np.ndarray:
    """n distinct RGB uint8 colours (evenly spaced hues)."""
    hsv = np.stack([np.linspace(0, 179, n, endpoint=False), np.full(n, 220), np.full(n, 255)], 1)
    return cv2.cvtColor(hsv.astype(np.uint8)[None], cv2.COLOR_HSV2RGB)[0]


def draw_detections(
    rgb: np.ndarray,
    boxes: np.ndarray,
    scores: np.ndarray,
    class_ids: np.ndarray,
    masks: np.ndarray,
    class_names: list[str],
    alpha: float = 0.45,
    show_scores: bool = True,
) -> np.ndarray:
    """Overlay masks (tinted), boxes and 'name score' labels on a copy of an RGB uint8 image."""
    out = rgb.copy()
    colors = class_colors(max(len(class_names), 1))
    for k in np.argsort(scores):  # best drawn last, on top
        c = tuple(int(v) for v in colors[int(class_ids[k]) % len(colors)])
        if masks is not None and len(masks):
            m = masks[k]
            out[m] = (out[m] * (1 - alpha) + np.array(c) * alpha).astype(np.uint8)
            contours, _ = cv2.findContours(m.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
            cv2.drawContours(out, contours, -1, c, 1)
        x1, y1, x2, y2 = (int(round(v)) for v in boxes[k])
        cv2.rectangle(out, (x1, y1), (x2, y2), c, 1)
        label = class_names[int(class_ids[k])] + (f" {scores[k]:.2f}" if show_scores else "")
        (tw, th), _ = cv2.getTextSize(label, cv2.FONT_HERSHEY_SIMPLEX, 0.4, 1)
        ty = max(y1, th + 2)
        cv2.rectangle(out, (x1, ty - th - 2), (x1 + tw + 2, ty), c, -1)
        cv2.putText(out, label, (x1 + 1, ty - 2), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (0, 0, 0), 1, cv2.LINE_AA)
    return out
