"""Part 1, continued: the drug catalog (``catalog.yaml``) and the Cornell grasp files under corrupt input.

The same rules as ``readers``: a clear error or a warning naming the file for every case, good items of a
batch still load, and no corpus file changes on disk.
"""

from __future__ import annotations

import json
import time
import warnings
from pathlib import Path

import numpy as np

from evaluation.reliability.common import Row, classify, fingerprint, tally
from evaluation.reliability.readers import _check_disk


def catalog(work: Path) -> Row:
    """sim_datagen.catalog.load_catalog (``sim.catalog``, the data set's catalog.yaml) on generated bad catalogs."""
    import yaml

    from sim_datagen.catalog import DEFAULT_CATALOG, load_catalog

    row = Row("1 readers: catalog.yaml")
    t0 = time.perf_counter()
    folder = work / "catalog"
    folder.mkdir(parents=True)
    good = yaml.safe_load(DEFAULT_CATALOG.read_text())
    text = yaml.safe_dump(good, sort_keys=False)
    cases: list[tuple[str, Path, str]] = []

    def write(name: str, content, expect: str = "reject") -> None:
        p = folder / f"{name}.yaml"
        if isinstance(content, bytes):
            p.write_bytes(content)
        elif isinstance(content, str):
            p.write_text(content)
        else:
            p.write_text(yaml.safe_dump(content, sort_keys=False))
        cases.append((name, p, expect))

    def drug(**kw) -> dict:
        d = json.loads(json.dumps(good))
        d["drugs"][0].update(kw)
        return d

    write("empty", "")
    write("truncated", text[: len(text) // 3])
    write("tab_indented", "drugs:\n\t- {short: A}\n")
    write("nested_bomb", "[" * 50_000 + "]" * 50_000)
    write("utf16", text.encode("utf-16"))
    write("bom", b"\xef\xbb\xbf" + text.encode(), "any")
    write("binary_garbage", np.random.default_rng(2).bytes(3000))
    write("python_object_tag", "drugs: !!python/object/apply:os.system ['echo pwned']\n")
    write("top_level_list", [1, 2])
    write("drugs_missing", {"classes": good["drugs"]})
    write("drugs_empty", {"drugs": []})
    write("drugs_mapping", {"drugs": {"Yun": good["drugs"][0]}})
    write("entry_string", {"drugs": ["Yun"]})
    write("entry_number", {"drugs": [7]})
    write("short_missing", {"drugs": [{k: v for k, v in good["drugs"][0].items() if k != "short"}]})
    write("shape_unknown", drug(shape="sphere"))
    write("size_strings", drug(size_mm=["a", "b"]))
    write("size_number", drug(size_mm=35))
    write("size_three_for_cylinder", drug(size_mm=[35, 75, 10]))
    write("size_negative", drug(size_mm=[-35, 75]))
    write("size_nan", drug(size_mm=[float("nan"), 75]))
    write("size_inf", drug(size_mm=[float("inf"), 75]))
    write("too_wide_for_the_stroke", drug(size_mm=[200, 75]))
    write("mass_zero", drug(mass_kg=0))
    write("mass_string", drug(mass_kg="heavy"))
    write("mass_nan", drug(mass_kg=float("nan")))
    write("mass_null", drug(mass_kg=None))
    write("colour_name", drug(body="red"))
    write("colour_nested", drug(body=[[1, 2, 3]]))
    write("duplicate_short", {"drugs": [good["drugs"][0], good["drugs"][0]]})
    write("extra_key", drug(barcode="6901234567890"), "accept")
    write("one_drug_only", {"drugs": good["drugs"][:1]}, "accept")
    (folder / "folder.yaml").mkdir()
    cases.append(("folder_named_yaml", folder / "folder.yaml", "reject"))
    cases.append(("missing", folder / "missing.yaml", "reject"))
    before = fingerprint(folder)
    for name, p, expect in cases:
        tally(row, name, classify(lambda p=p: load_catalog(p), [p.name]), expect)
    try:
        ok = len(load_catalog(DEFAULT_CATALOG)) == len(good["drugs"])
    except Exception:  # noqa: BLE001
        ok = False
    if not ok:
        row.lost_or_modified += 1
        row.failures.append("catalog: the default catalog no longer loads after the bad cases")
    _check_disk(row, before, fingerprint(folder))
    row.seconds = time.perf_counter() - t0
    row.notes.append("reader: sim_datagen.catalog.load_catalog")
    return row


def cornell(work: Path) -> Row:
    """helper A's Cornell reader (``datasets.cornell``): ``read_cpos`` + the image, per item, then the batch
    (``CornellDataModule.load_split`` over a folder of every case and good items). Reported, not fixed (A's file)."""
    import cv2

    from datasets.cornell import CornellDataModule, read_cpos
    from datasets.grasp_data import read_rgb

    row = Row("1 readers: Cornell grasp files (helper A)")
    t0 = time.perf_counter()
    folder = work / "cornell"
    folder.mkdir(parents=True)
    rng = np.random.default_rng(4)
    img = rng.integers(0, 255, (120, 160, 3), dtype=np.uint8)
    rect = "50.0 40.0\n90.0 40.0\n90.0 60.0\n50.0 60.0\n"
    cases: list[tuple[str, Path, Path, str]] = []
    idx = [100]

    def item(name: str, cpos, png=None, expect: str = "reject") -> None:
        i = idx[0]
        idx[0] += 1
        c, p = folder / f"pcd{i:04d}cpos.txt", folder / f"pcd{i:04d}r.png"
        if cpos == "DIR":
            c.mkdir()
        elif cpos is not None:
            (c.write_bytes if isinstance(cpos, bytes) else c.write_text)(cpos)
        if png is None:
            cv2.imwrite(str(p), img)
        elif png == "MISSING":
            pass
        else:
            p.write_bytes(png)
        cases.append((name, c, p, expect))

    good_png = cv2.imencode(".png", img)[1].tobytes()
    item("empty_file", "")
    item("three_lines", "50 40\n90 40\n90 60\n")
    item("five_lines", rect + "1 2\n")
    item("nan_coordinate", rect.replace("90.0 40.0", "NaN 40.0"))
    item("all_nan_rectangle", "NaN NaN\n" * 4)
    item("inf_coordinate", rect.replace("90.0 40.0", "inf 40.0"))
    item("garbage_line", rect.replace("90.0 40.0", "hello world"))
    item("one_number_per_line", "50\n90\n90\n50\n")
    item("comma_separated", rect.replace(" ", ","))
    item("three_numbers_per_line", rect.replace("\n", " 7\n"), expect="any")
    item("binary_garbage", rng.bytes(2000))
    item("utf16", rect.encode("utf-16"))
    item("bom", b"\xef\xbb\xbf" + rect.encode(), expect="any")
    item("folder_named_cpos", "DIR")
    item("huge_coordinates", rect.replace("90.0 40.0", "1e308 1e308"))
    item("outside_the_image", rect.replace("90.0", "5000.0"))
    item("negative_coordinates", rect.replace("50.0", "-500.0"))
    item("degenerate_rectangle", "50 40\n" * 4)
    item("crlf_line_endings", rect.replace("\n", "\r\n"), expect="accept")
    item("tab_separated", rect.replace(" ", "\t"), expect="accept")
    item("trailing_blank_lines", rect + "\n\n\n", expect="accept")
    item("scientific_notation", rect.replace("50.0", "5.0e1"), expect="accept")
    item("two_rectangles", rect + rect, expect="accept")
    item("png_truncated", rect, good_png[: len(good_png) // 2])
    item("png_empty", rect, b"")
    item("png_random_bytes", rect, rng.bytes(3000))
    item("png_grey", rect, cv2.imencode(".png", img[..., 0])[1].tobytes(), expect="any")
    item("png_16bit", rect, cv2.imencode(".png", img.astype(np.uint16) * 257)[1].tobytes(), expect="any")
    item("png_1x1", rect, cv2.imencode(".png", img[:1, :1])[1].tobytes())
    item("png_missing", rect, "MISSING")
    item("png_text", rect, b"not a png")
    item("cpos_missing", None)
    good = {}  # good items (ids 0..3): each its own rectangle, so the batch's records can be told apart
    for k in range(4):
        cv2.imwrite(str(folder / f"pcd{k:04d}r.png"), img)
        (folder / f"pcd{k:04d}cpos.txt").write_text(rect.replace("50.0", f"{51.0 + k:.1f}"))
        good[k] = [(g.cx, g.cy, g.angle, g.width, g.jaw) for g in read_cpos(folder / f"pcd{k:04d}cpos.txt")]
    before = fingerprint(folder)

    for name, c, p, expect in cases:  # an item = its rectangles + its image, as load_split reads them
        out = classify(lambda c=c, p=p: (read_cpos(c), read_rgb(p)), [c.name, p.name])
        tally(row, name, out, expect)
    # the batch: every split of a CornellDataModule over the whole folder
    dm = CornellDataModule(str(folder), split_seed=0, num_workers=0)
    loaded = []
    for split in ("train", "val", "test"):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:
                items, _ = dm.load_split(split)
                loaded += [[(g.cx, g.cy, g.angle, g.width, g.jaw) for g in it.positives] for it in items]
            except Exception as e:  # noqa: BLE001
                row.crashes += 1
                row.failures.append(f"{row.part} / CornellDataModule.load_split({split!r}) over the folder: "
                                    f"{type(e).__name__}: {str(e)[:200]}")
    lost = [k for k, v in good.items() if v not in loaded]
    if lost:
        row.lost_or_modified += len(lost)
        row.failures.append(f"{row.part}: good items {lost} not loaded by the batch (its splits stopped at a bad file)")
    row.notes.append(
        f"batch: CornellDataModule.load_split over a folder of {len(cases)} cases + {len(good)} good items "
        f"(train/val/test): {len(loaded)} records, good items lost: {lost}"
    )
    _check_disk(row, before, fingerprint(folder))
    row.seconds = time.perf_counter() - t0
    return row
