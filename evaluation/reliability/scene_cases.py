"""Generated corrupt scene files: depth PNGs, images and meta.json, each as a copy of a good generated scene
with one file replaced. ``expect`` per reader: scene readers (``datasets.scene_io``, ``sim_datagen.preview``)
accept only the generator's formats; folder-of-images readers (``datasets.sr_data``) convert grey / alpha /
16-bit on purpose, so there those are valid variants."""

from __future__ import annotations

import json
import shutil
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np


@dataclass
class SceneCase:
    name: str
    scene: Path  # the case's scene folder (a copy of a good scene, one file replaced)
    file: str  # which file of it is damaged
    expect: dict = field(default_factory=dict)  # reader key -> reject / accept / any; "default": reject

    def expected(self, reader: str) -> str:
        return self.expect.get(reader, self.expect.get("default", "reject"))


def copy_scene(src: Path, root: Path, index: int) -> Path:
    """Copy scene ``src`` to ``root/scene_<index>`` with its LabelMe file and scene_id renamed to match."""
    dst = root / f"scene_{index:06d}"
    shutil.copytree(src, dst)
    (dst / f"{src.name}.json").rename(dst / f"{dst.name}.json")
    meta = json.loads((dst / "meta.json").read_text())
    meta["scene_id"] = dst.name
    (dst / "meta.json").write_text(json.dumps(meta, indent=1))
    return dst


def _png(arr: np.ndarray) -> bytes:
    ok, buf = cv2.imencode(".png", arr)
    assert ok
    return buf.tobytes()


def build(good: Path, root: Path, start: int = 100) -> list[SceneCase]:
    """Cases built from the good scene folder ``good`` into ``root`` (scene indices from ``start``)."""
    rgb = cv2.imread(str(good / "rgb.png"), cv2.IMREAD_UNCHANGED)
    depth = cv2.imread(str(good / "depth.png"), cv2.IMREAD_UNCHANGED)
    meta = json.loads((good / "meta.json").read_text())
    h, w = depth.shape
    cases: list[SceneCase] = []

    def case(name: str, file: str, content, **expect) -> None:
        d = copy_scene(good, root, start + len(cases))
        p = d / file
        if content is None:
            p.unlink()
        elif content == "DIR":
            p.unlink()
            p.mkdir()
        elif isinstance(content, bytes):
            p.write_bytes(content)
        elif isinstance(content, str):
            p.write_text(content)
        else:
            p.write_text(json.dumps(content, allow_nan=True))
        cases.append(SceneCase(name, d, file, expect))

    good_depth = _png(depth)
    # --- depth.png -------------------------------------------------------------------------------------
    case("depth_8bit", "depth.png", _png((depth // 256).astype(np.uint8)))
    case("depth_8bit_scaled", "depth.png", _png(cv2.normalize(depth, None, 0, 255, cv2.NORM_MINMAX).astype(np.uint8)))
    case("depth_3_channels", "depth.png", _png(np.dstack([depth] * 3)))
    case("depth_wrong_size", "depth.png", _png(depth[::2, ::2].copy()))
    case("depth_transposed", "depth.png", _png(depth.T.copy()))
    case("depth_all_zeros", "depth.png", _png(np.zeros_like(depth)))  # a warning naming the file
    case("depth_truncated", "depth.png", good_depth[: len(good_depth) // 2])
    case("depth_empty_file", "depth.png", b"")
    case("depth_random_bytes", "depth.png", np.random.default_rng(0).bytes(5000))
    case("depth_is_folder", "depth.png", "DIR")
    case("depth_missing", "depth.png", None)
    case("depth_1x1", "depth.png", _png(np.full((1, 1), 500, np.uint16)))
    case("depth_float_tiff", "depth.png", cv2.imencode(".tiff", depth.astype(np.float32))[1].tobytes())
    case("depth_last_bytes_cut", "depth.png", good_depth[:-20])
    case("depth_header_only", "depth.png", good_depth[:33])
    case("depth_png_bomb_header", "depth.png", bomb_png(100_000, 100_000, 16, 0))
    case("depth_4_channels", "depth.png", _png(cv2.merge([depth, depth, depth, depth])))
    case("depth_8bit_jpeg", "depth.png", cv2.imencode(".jpg", (depth // 256).astype(np.uint8))[1].tobytes())
    case("depth_bmp", "depth.png", cv2.imencode(".bmp", (depth // 256).astype(np.uint8))[1].tobytes())
    case("depth_one_row", "depth.png", _png(depth[:1].copy()))
    case("depth_one_pixel_wider", "depth.png", _png(np.pad(depth, ((0, 0), (0, 1)))))
    case("depth_lowres_size", "depth.png", _png(cv2.resize(depth, (w // 2, h // 2), interpolation=cv2.INTER_NEAREST)))
    case("depth_text_file", "depth.png", "depth in mm\n")
    case("depth_rgb_of_the_scene", "depth.png", good_rgb_bytes(good))
    case("depth_random_uint16", "depth.png", _png(np.random.default_rng(3).integers(1, 65535, depth.shape).astype(np.uint16)),
         default="accept")  # valid format, nonsense values: no reader can tell
    case("depth_mostly_zero", "depth.png", _png(np.where(np.arange(depth.size).reshape(depth.shape) % 97 == 0, depth, 0)
                                                .astype(np.uint16)), default="accept")
    case("depth_tiff_uint16", "depth.png", cv2.imencode(".tiff", depth)[1].tobytes(), default="accept")
    case("depth_16bit_palette_like_8bit_grey", "depth.png", _png((depth % 256).astype(np.uint8)))
    case("depth_saturated", "depth.png", _png(np.full_like(depth, 65535)), default="accept")
    # --- rgb.png -----------------------------------------------------------------------------------------
    good_rgb = _png(rgb)
    lr = cv2.imread(str(good / "rgb_lr.png"), cv2.IMREAD_UNCHANGED)
    folder_ok = {"sr": "accept", "labelme": "accept"}  # readers of any folder of images convert these
    case("rgb_truncated", "rgb.png", good_rgb[: len(good_rgb) // 2])
    case("rgb_last_bytes_cut", "rgb.png", good_rgb[:-20])
    case("rgb_16bit", "rgb.png", _png(rgb.astype(np.uint16) * 257), **folder_ok)
    case("rgb_grey", "rgb.png", _png(cv2.cvtColor(rgb, cv2.COLOR_BGR2GRAY)), **folder_ok)
    case("rgb_grey_16bit", "rgb.png", _png(cv2.cvtColor(rgb, cv2.COLOR_BGR2GRAY).astype(np.uint16) * 257),
         sr="accept", labelme="reject")  # (labelme: a warning that it was scaled)
    case("rgb_alpha", "rgb.png", _png(cv2.cvtColor(rgb, cv2.COLOR_BGR2BGRA)), **folder_ok)
    case("rgb_1x1", "rgb.png", _png(rgb[:1, :1].copy()))
    case("rgb_wrong_size", "rgb.png", _png(rgb[: h // 2, : w // 2].copy()))
    case("rgb_empty_file", "rgb.png", b"")
    case("rgb_random_bytes", "rgb.png", np.random.default_rng(1).bytes(5000))
    case("rgb_is_folder", "rgb.png", "DIR")
    case("rgb_missing", "rgb.png", None)
    case("rgb_jpeg_content", "rgb.png", cv2.imencode(".jpg", rgb)[1].tobytes(), default="accept")
    # (a JPEG named .png: same size and mode, readers decode by content)
    case("rgb_text_file", "rgb.png", "not an image\n")
    case("rgb_header_only", "rgb.png", good_rgb[:33])
    case("rgb_png_bomb_header", "rgb.png", bomb_png(100_000, 100_000, 8, 2))
    case("rgb_16bit_alpha", "rgb.png", _png(cv2.cvtColor(rgb, cv2.COLOR_BGR2BGRA).astype(np.uint16) * 257), **folder_ok)
    case("rgb_transposed", "rgb.png", _png(rgb.transpose(1, 0, 2).copy()))
    case("rgb_one_pixel_taller", "rgb.png", _png(np.pad(rgb, ((0, 1), (0, 0), (0, 0)))))
    case("rgb_lowres_in_place", "rgb.png", _png(lr))
    case("rgb_depth_in_place", "rgb.png", good_depth, sr="accept")  # (sr: same as a 16-bit grey photo)
    case("rgb_bmp_content", "rgb.png", cv2.imencode(".bmp", rgb)[1].tobytes(), default="accept")
    case("rgb_tiff_content", "rgb.png", cv2.imencode(".tiff", rgb)[1].tobytes(), default="accept")
    case("rgb_all_black", "rgb.png", _png(np.zeros_like(rgb)), default="accept")
    case("rgb_one_row", "rgb.png", _png(rgb[:1].copy()))
    case("rgb_palette", "rgb.png", palette_png(rgb), default="accept")
    # --- rgb_lr.png (the SR pairs) -------------------------------------------------------------------
    case("rgb_lr_wrong_scale", "rgb_lr.png", _png(lr[: lr.shape[0] // 2, : lr.shape[1] // 2].copy()))
    case("rgb_lr_truncated", "rgb_lr.png", _png(lr)[:300])
    # --- meta.json -------------------------------------------------------------------------------------
    def m(**kw):
        d = json.loads(json.dumps(meta))
        for k, v in kw.items():
            if v is _DROP:
                d.pop(k, None)
            else:
                d[k] = v
        return d

    def _set(obj: dict, kw: dict) -> None:
        for k, v in kw.items():
            if v is _DROP:
                obj.pop(k, None)
            else:
                obj[k] = v

    def inst(**kw):
        d = json.loads(json.dumps(meta))
        _set(d["instances"][0], kw)
        return d

    def grasp(**kw):
        d = json.loads(json.dumps(meta))
        i = next(k for k, it in enumerate(d["instances"]) if it.get("grasps"))
        _set(d["instances"][i]["grasps"][0], kw)
        return d

    text = json.dumps(meta)
    case("meta_nested_bomb", "meta.json", "[" * 100_000 + "]" * 100_000)
    case("meta_truncated", "meta.json", text[: len(text) // 2])
    case("meta_empty", "meta.json", "")
    case("meta_top_level_list", "meta.json", "[]")
    case("meta_utf16", "meta.json", text.encode("utf-16"))
    case("meta_bom", "meta.json", b"\xef\xbb\xbf" + text.encode(), default="any")
    case("meta_is_folder", "meta.json", "DIR")
    case("meta_missing", "meta.json", None)
    case("meta_5000_digit_int", "meta.json", text.replace('"seed": ', '"seed": 1' + "0" * 5000 + ", \"_s\": ", 1))
    case("meta_width_string", "meta.json", m(width=str(w)), grasp="any")
    case("meta_width_zero", "meta.json", m(width=0), grasp="any")
    case("meta_height_missing", "meta.json", m(height=_DROP), grasp="any")
    case("meta_camera_missing", "meta.json", m(camera=_DROP), grasp="any")
    case("meta_K_2x2", "meta.json", m(camera=dict(meta["camera"], K=[[1, 0], [0, 1]])), grasp="any")
    case("meta_K_nan", "meta.json", m(camera=dict(meta["camera"], K=[[float("nan")] * 3] * 3)), grasp="any")
    case("meta_T_3x4", "meta.json", m(camera=dict(meta["camera"], T_world_cam=meta["camera"]["T_world_cam"][:3])), grasp="any")
    case("meta_instances_object", "meta.json", m(instances={"0": meta["instances"][0]}))
    case("meta_instances_missing", "meta.json", m(instances=_DROP))
    case("meta_group_id_string", "meta.json", inst(group_id="1"))
    case("meta_group_id_duplicate", "meta.json", m(instances=[meta["instances"][0]] * 2))
    case("meta_class_number", "meta.json", inst(**{"class": 3}))
    case("meta_completeness_1_5", "meta.json", inst(completeness=1.5), grasp="any")
    case("meta_grasps_object", "meta.json", inst(grasps={"a": 1}))
    case("meta_grasp_center_3_values", "meta.json", grasp(center_px=[1.0, 2.0, 3.0]))
    case("meta_grasp_angle_nan", "meta.json", grasp(angle_rad=float("nan")))
    case("meta_grasp_angle_string", "meta.json", grasp(angle_rad="0.5"))
    case("meta_grasp_width_negative", "meta.json", grasp(width_px=-5.0))
    case("meta_grasp_jaw_missing", "meta.json", grasp(jaw_size_px=_DROP))
    case("meta_scene_id_number", "meta.json", m(scene_id=7), grasp="any")
    case("meta_extra_key", "meta.json", m(comment="a note a user added"), default="accept")
    case("meta_no_instances", "meta.json", m(instances=[]), default="accept", grasp="any")
    # (grasp="any": fields helper A's grasp reader does not read)
    return cases


def good_rgb_bytes(good: Path) -> bytes:
    return (good / "rgb.png").read_bytes()


def palette_png(bgr: np.ndarray) -> bytes:
    import io

    import PIL.Image

    buf = io.BytesIO()
    PIL.Image.fromarray(bgr[..., ::-1].copy()).quantize(64).save(buf, format="PNG")
    return buf.getvalue()


def bomb_png(w: int, h: int, bit_depth: int, colour_type: int) -> bytes:
    """A PNG whose header declares w x h pixels, with a tiny IDAT (a decompression bomb's header)."""
    import zlib

    def chunk(t: bytes, data: bytes) -> bytes:
        return len(data).to_bytes(4, "big") + t + data + zlib.crc32(t + data).to_bytes(4, "big")

    ihdr = w.to_bytes(4, "big") + h.to_bytes(4, "big") + bytes([bit_depth, colour_type, 0, 0, 0])
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(b"\0" * 64)) + chunk(b"IEND", b"")


class _Drop:
    pass


_DROP = _Drop()
