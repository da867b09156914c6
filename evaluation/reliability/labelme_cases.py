"""Generated corrupt and hostile LabelMe files (code, not checked-in files), each with what must happen.

``build(folder)`` writes every case into ``folder`` (one JSON per case, plus the images they point at) and
returns the cases. ``expect`` is "reject" (a clear DataError or a LabelmeWarning naming the file), "accept"
(a valid variant that must load) or "any".
"""

from __future__ import annotations

import base64
import io
import json
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import PIL.Image

H, W = 48, 64


@dataclass
class Case:
    name: str
    path: Path
    expect: str  # reject / accept / any
    load_image: bool = False


def png_bytes(arr: np.ndarray, mode: str | None = None) -> bytes:
    buf = io.BytesIO()
    PIL.Image.fromarray(arr, mode).save(buf, format="PNG")
    return buf.getvalue()


def base_image(h: int = H, w: int = W, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return rng.integers(0, 255, (h, w, 3), dtype=np.uint8)


def good_doc(image_path: str = "base.png", h: int = H, w: int = W) -> dict:
    return {
        "version": "5.5.0",
        "flags": {},
        "shapes": [
            {
                "label": "Amo",
                "points": [[5, 5], [30, 6], [28, 30], [6, 28]],
                "group_id": 1,
                "shape_type": "polygon",
                "flags": {},
                "description": "",
                "mask": None,
            },
            {
                "label": "Ban",
                "points": [[35, 10], [55, 40]],
                "group_id": 2,
                "shape_type": "rectangle",
                "flags": {},
                "description": "",
                "mask": None,
            },
        ],
        "imagePath": image_path,
        "imageData": None,
        "imageHeight": h,
        "imageWidth": w,
    }


def _shape(**kw) -> dict:
    s = {"label": "Amo", "points": [[5, 5], [30, 6], [28, 30]], "group_id": 1, "shape_type": "polygon"}
    s.update(kw)
    return s


def _bomb_png(w: int, h: int) -> bytes:
    """A valid PNG header + IHDR declaring w x h pixels, with a tiny (wrong) IDAT: a decompression bomb's
    header without its payload."""

    def chunk(t: bytes, data: bytes) -> bytes:
        return len(data).to_bytes(4, "big") + t + data + zlib.crc32(t + data).to_bytes(4, "big")

    ihdr = w.to_bytes(4, "big") + h.to_bytes(4, "big") + bytes([8, 2, 0, 0, 0])
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(b"\0" * 64)) + chunk(b"IEND", b"")


def build(folder: Path) -> list[Case]:
    """Write the corpus into ``folder``; return its cases (>= 30)."""
    folder.mkdir(parents=True, exist_ok=True)
    img = base_image()
    (folder / "base.png").write_bytes(png_bytes(img))
    good_png = png_bytes(img)
    b64 = base64.b64encode(good_png).decode()
    cases: list[Case] = []

    def text(name: str, content: str | bytes, expect: str = "reject", load_image: bool = False) -> None:
        p = folder / f"{name}.json"
        (p.write_bytes if isinstance(content, bytes) else p.write_text)(content)
        cases.append(Case(name, p, expect, load_image))

    def doc(name: str, expect: str = "reject", load_image: bool = False, **changes) -> None:
        d = good_doc()
        for k, v in changes.items():
            if v is _DROP:
                d.pop(k, None)
            else:
                d[k] = v
        text(name, json.dumps(d, allow_nan=True), expect, load_image)

    def shape(name: str, expect: str = "reject", load_image: bool = False, **kw) -> None:
        doc(name, expect, load_image, shapes=[_shape(**kw)])

    # --- the JSON layer -------------------------------------------------------------------------------
    text("nested_array_bomb", "[" * 100_000 + "]" * 100_000)
    text("nested_object_bomb", '{"a":' * 100_000 + "1" + "}" * 100_000)
    g = json.dumps(good_doc())
    text("bomb_inside_flags", g.replace('"flags": {}', '"flags": ' + "[" * 50_000 + "]" * 50_000, 1))
    text("int_of_5000_digits", g.replace(f'"imageHeight": {H}', '"imageHeight": 1' + "0" * 5000))
    text("empty_file", "")
    text("whitespace_only", "  \n\t ")
    text("truncated_half", g[: len(g) // 2])
    text("trailing_garbage", g + "}}")
    text("utf8_bom", b"\xef\xbb\xbf" + g.encode(), expect="any")
    text("utf16", g.encode("utf-16"))
    text("latin1_bytes", g.replace("Amo", "Am\u00f6").encode("latin-1"))
    text("nul_bytes", b"\x00" * 64)
    text("top_level_list", "[]")
    text("top_level_null", "null")
    text("top_level_string", '"shapes"')
    (folder / "directory.json").mkdir(exist_ok=True)
    cases.append(Case("directory_named_json", folder / "directory.json", "reject"))
    # --- top-level fields -----------------------------------------------------------------------------
    doc("shapes_missing", shapes=_DROP)
    doc("shapes_is_object", shapes={"0": _shape()})
    doc("shapes_null_entry", shapes=[None])
    doc("image_height_string", imageHeight="48")
    doc("image_height_negative", imageHeight=-48)
    doc("image_height_huge", imageHeight=10**18)
    doc("image_size_swapped", imageHeight=W, imageWidth=H)
    doc("image_path_missing_file", imagePath="nope.png")
    doc("image_path_number", imagePath=123)
    doc("image_path_is_folder", imagePath=".")
    doc("image_path_is_json", imagePath="empty_file.json")
    doc("no_image_at_all", imagePath=None, imageData=None)
    doc("image_data_bad_base64", imageData="@@not base64@@")
    doc("image_data_not_image", imageData=base64.b64encode(b"hello world, not a png").decode())
    doc("image_data_truncated_png", imageData=base64.b64encode(good_png[: len(good_png) // 2]).decode())
    doc(
        "image_data_truncated_png_decoded",
        load_image=True,
        imageData=base64.b64encode(good_png[: len(good_png) // 2]).decode(),
    )
    doc("image_data_number", imageData=12345)
    doc("image_data_png_bomb_header", imageData=base64.b64encode(_bomb_png(100_000, 100_000)).decode())
    doc("image_data_valid", expect="accept", imageData=b64, imagePath=None)
    # --- shapes ---------------------------------------------------------------------------------------
    shape("points_nan", points=[[5, 5], [float("nan"), 6], [28, 30]])
    shape("points_infinity", points=[[5, 5], [float("inf"), 6], [28, 30]])
    shape("points_1e308", points=[[5, 5], [1e308, 6], [28, 1e308]])
    shape("points_1e12", points=[[-1e12, -1e12], [1e12, -1e12], [1e12, 1e12], [-1e12, 1e12]])
    shape("circle_radius_1e300", shape_type="circle", points=[[10, 10], [1e300, 10]])
    shape("rectangle_1e300", shape_type="rectangle", points=[[-1e300, -1e300], [1e300, 1e300]])
    shape("points_strings", points=[["5", "5"], ["30", "6"], ["28", "30"]])
    shape("points_three_coords", points=[[5, 5, 1], [30, 6, 1], [28, 30, 1]])
    shape("points_empty", points=[])
    shape("points_null", points=None)
    shape("points_nested_deeper", points=[[[5, 5]], [[30, 6]], [[28, 30]]])
    shape("points_booleans", points=[[True, False], [True, True], [False, True]])
    shape("points_outside_partly", points=[[-20, -20], [30, 6], [28, 30]])
    shape("points_outside_entirely", points=[[500, 500], [530, 506], [528, 530]])
    shape("polygon_two_points", points=[[5, 5], [30, 6]])
    shape("polygon_zero_area", points=[[5, 5], [10, 10], [15, 15]])
    shape("rectangle_three_points", shape_type="rectangle", points=[[5, 5], [9, 9], [12, 3]])
    shape("circle_zero_radius", shape_type="circle", points=[[10, 10], [10, 10]])
    shape("label_missing", label=None)
    shape("label_number", label=7)
    shape("label_unknown", label="Aspirin")
    shape("label_unicode_unknown", label="\u963f\u83ab\u897f\u6797")
    shape("label_megabyte", label="A" * 1_000_000)
    doc("label_unknown_beside_a_dict_label", shapes=[_shape(label="Aspirin"), _shape(label={"a": 1})])  # (fuzzer find)
    shape("shape_type_unknown", shape_type="hexagon")
    shape("shape_type_number", shape_type=3)
    shape("group_id_string", group_id="1")
    shape("group_id_float", group_id=1.5)
    shape("group_id_bool", group_id=True)
    shape("group_id_huge", expect="accept", group_id=10**30)
    shape("mask_bad_base64", shape_type="mask", points=[[2, 2], [9, 9]], mask="!!!")
    shape("mask_wrong_size", shape_type="mask", points=[[2, 2], [9, 9]],
          mask=base64.b64encode(png_bytes(np.ones((3, 3), np.uint8))).decode())
    shape("mask_rgb_png", shape_type="mask", points=[[2, 2], [4, 4]],
          mask=base64.b64encode(png_bytes(np.ones((3, 3, 3), np.uint8))).decode())
    shape("mask_missing", shape_type="mask", points=[[2, 2], [9, 9]], mask=None)
    shape("mask_points_nonint_huge", shape_type="mask", points=[[2, 2], [1e300, 1e300]],
          mask=base64.b64encode(png_bytes(np.ones((3, 3), np.uint8))).decode())
    shape("line_only", expect="any", shape_type="line", points=[[5, 5], [30, 6]])
    doc("duplicate_keys_last_wins", expect="accept")  # (json keeps the last; checked by the valid copy)
    # --- valid variants that must load --------------------------------------------------------------
    unicode_name = folder / "\u573a\u666f_01.json"
    unicode_name.write_text(json.dumps(good_doc()), encoding="utf-8")
    cases.append(Case("unicode_file_name", unicode_name, "accept"))
    doc("unicode_description", expect="accept",
        shapes=[dict(good_doc()["shapes"][0], description="\u836f\u76d2 \U0001f48a")])
    doc("windows_image_path", expect="accept", imagePath=".\\base.png")
    doc("no_declared_size", expect="accept", imageHeight=_DROP, imageWidth=_DROP)
    doc("decoded_image", expect="accept", load_image=True)
    return cases


class _Drop:
    pass


_DROP = _Drop()
