"""Part 1: every reader under a generated corpus of corrupt and hostile inputs.

For each reader: every case must end in a clear error or a warning naming the file (valid variants must
load); a batch over bad and good items together must finish with the good items loaded unchanged; and no
file of the corpus may change on disk (SHA-256 of every file before and after).
"""

from __future__ import annotations

import json
import shutil
import time
import warnings
from pathlib import Path

import numpy as np

from evaluation.reliability.common import Outcome, Row, changed_files, classify, fingerprint, tally


def _good_labelme(folder: Path, n: int = 5) -> list[Path]:
    from evaluation.reliability.labelme_cases import base_image, good_doc, png_bytes

    out = []
    for i in range(n):
        (folder / f"good_{i}.png").write_bytes(png_bytes(base_image(seed=i + 1)))
        doc = good_doc(f"good_{i}.png")
        doc["shapes"][0]["points"][0] = [5 + i, 5]
        p = folder / f"good_{i}.json"
        import json

        p.write_text(json.dumps(doc))
        out.append(p)
    return out


def _sample_key(s) -> tuple:
    return (s.masks.tobytes(), s.masks.shape, tuple(s.labels), tuple(s.group_ids), s.boxes.tobytes())


def labelme(work: Path) -> Row:
    """datasets.labelme: load_labelme on every case, then load_labelme_folder over all cases + good files."""
    from datasets.labelme import load_labelme, load_labelme_folder
    from evaluation.reliability import labelme_cases

    row = Row("1 readers: LabelMe JSON")
    t0 = time.perf_counter()
    folder = work / "labelme"
    cases = labelme_cases.build(folder)
    good = _good_labelme(folder)
    ref_dir = work / "labelme_ref"
    ref_dir.mkdir()
    for p in good:
        shutil.copy(p, ref_dir)
        shutil.copy(p.with_suffix(".png"), ref_dir)
    reference = {p.name: _sample_key(load_labelme(ref_dir / p.name)) for p in good}
    before = fingerprint(folder)
    for case in cases:
        out = classify(lambda c=case: load_labelme(c.path, load_image=c.load_image), [case.path.name])
        tally(row, case.name, out, case.expect)
    # the batch: every case beside the good files in one folder
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            report = load_labelme_folder(folder)
        except Exception as e:  # noqa: BLE001
            report = None
            row.crashes += 1
            row.failures.append(f"{row.part} / folder load over all cases: {type(e).__name__}: {e}"[:300])
    if report is not None:
        loaded = {s.json_path.name: _sample_key(s) for s in report.samples}
        for p in good:
            if loaded.get(p.name) != reference[p.name]:
                row.lost_or_modified += 1
                row.failures.append(f"{row.part} / good file {p.name} lost or changed by the folder load")
        bad_names = {p.name for p, _ in report.bad}
        unnamed = [p.name for p, msg in report.bad if p.name not in msg]
        if unnamed:
            row.crashes += len(unnamed)
            row.failures.append(f"{row.part} / folder load: bad files reported without their name: {unnamed}")
        row.notes.append(
            f"folder load over {len(report.samples) + len(report.bad)} files ({len(cases)} cases + "
            f"{len(good)} good): {len(report.samples)} loaded (all {len(good)} good ones unchanged: "
            f"{all(loaded.get(p.name) == reference[p.name] for p in good)}), {len(bad_names)} reported bad, "
            f"{len(report.warnings)} shape warnings"
        )
    _check_disk(row, before, fingerprint(folder))
    row.seconds = time.perf_counter() - t0
    return row


def _check_disk(row: Row, before: dict, after: dict) -> None:
    changed = changed_files(before, after)
    if changed:
        row.lost_or_modified += len(changed)
        row.failures.append(f"{row.part}: files changed/created/removed on disk: {changed[:10]}")
    else:
        row.notes.append(f"SHA-256 of all {len(before)} corpus entries identical before and after")


def _unused(*a):  # keep imports used by later readers
    return np, a


class CliError(ValueError):
    """A CLI that printed ``error: ...`` and exited 2: the clear-error path of an entry point."""


def _cli(main, argv: list[str]) -> None:
    """Call an entry point's ``main(argv)``; exit 2 with an ``error:`` line becomes CliError (clear)."""
    import contextlib
    import io

    err = io.StringIO()
    try:
        with contextlib.redirect_stderr(err):
            main(argv)
    except SystemExit as e:
        text = err.getvalue().strip()
        if e.code == 2 and text.startswith("error:"):
            raise CliError(text) from None
        raise RuntimeError(f"exit {e.code}: {text[-300:]}") from None


def models(work: Path) -> tuple[Row, Row]:
    """(model cards + ONNX row, checkpoints row)."""
    from evaluation.reliability import model_cases
    from inference.segmenter import Segmenter
    from inference.super_resolution import SuperResolver
    from training import export as export_cli

    t0 = time.perf_counter()
    m = model_cases.build_models(work / "base_models")
    build_s = time.perf_counter() - t0
    rgb = np.random.default_rng(0).integers(0, 255, (48, 64, 3), dtype=np.uint8)

    def use_seg(path):
        Segmenter.from_card(path, threads=1)(rgb)

    def use_sr(path):
        SuperResolver(path, threads=1)(rgb[:24, :32])

    cards = Row("1 readers: model cards + ONNX")
    t1 = time.perf_counter()
    folder = work / "cards"
    seg_cases, sr_cases = model_cases.card_cases(m, folder)
    before = fingerprint(folder)
    base_before = fingerprint(m.seg_onnx.parent)
    ref_seg = Segmenter.from_card(m.seg_onnx, threads=1)(rgb)
    ref_sr = SuperResolver(m.sr_onnx, threads=1)(rgb[:24, :32])
    for kind, cases, use in (("Segmenter", seg_cases, use_seg), ("SuperResolver", sr_cases, use_sr)):
        for case in cases:
            out = classify(lambda c=case, u=use: u(c.path), case.names or (case.path.name,))
            tally(cards, f"{kind} {case.name}", out, case.expect)
    # good items still load, and give the same answer, after every bad case in the same process
    after_seg = Segmenter.from_card(m.seg_onnx, threads=1)(rgb)
    after_sr = SuperResolver(m.sr_onnx, threads=1)(rgb[:24, :32])
    same = np.array_equal(after_seg.boxes, ref_seg.boxes) and np.array_equal(after_sr, ref_sr)
    if not same:
        cards.lost_or_modified += 1
        cards.failures.append("model cards: the valid models answer differently after the bad cases")
    cards.notes.append(f"valid Segmenter and SuperResolver load and answer identically after the bad cases: {same}")
    _check_disk(cards, before, fingerprint(folder))
    _check_disk(cards, base_before, fingerprint(m.seg_onnx.parent))
    cards.seconds = time.perf_counter() - t1 + build_s / 2
    cards.notes.append(f"tiny untrained base models built and exported in {build_s:.1f} s (half counted per row)")

    ckpts = Row("1 readers: checkpoints")
    t2 = time.perf_counter()
    folder = work / "ckpts"
    cases = model_cases.checkpoint_cases(m, folder)
    before = fingerprint(folder)
    out_dir = work / "export_out"
    from evaluation.reports.segmentation import checkpoint_classes, export_checkpoint

    def evaluation_load(path: Path) -> None:  # what report=segmentation does with checkpoint=...
        checkpoint_classes(path)
        export_checkpoint(path, work / "eval_models", None)

    for case in cases:
        names = (case.path.name,)
        out = classify(lambda c=case: _cli(export_cli.main, [f"checkpoint={c.path}", f"out={out_dir}"]), names)
        tally(ckpts, f"training.export {case.name}", out, case.expect)
        out = classify(lambda c=case: evaluation_load(c.path), names)
        tally(ckpts, f"evaluation report=segmentation {case.name}", out, case.expect)
    good_before = fingerprint(m.seg_ckpt.parent / "models")
    try:
        _cli(export_cli.main, [f"checkpoint={m.seg_ckpt}", f"out={work / 'export_good'}", "name=seg"])
        _cli(export_cli.main, [f"checkpoint={m.sr_ckpt}", f"out={work / 'export_good'}", "name=sr"])
        again = json.loads((work / "export_good" / "seg.json").read_text())
        ok = again["classes"] == json.loads(m.seg_onnx.with_suffix(".json").read_text())["classes"]
    except Exception as e:  # noqa: BLE001
        ok = False
        ckpts.failures.append(f"checkpoints: the valid checkpoints no longer export: {type(e).__name__}: {e}")
    if not ok:
        ckpts.lost_or_modified += 1
    ckpts.notes.append(f"valid seg and SR checkpoints still export after the bad cases: {ok}")
    _check_disk(ckpts, before, fingerprint(folder))
    _check_disk(ckpts, good_before, fingerprint(m.seg_ckpt.parent / "models"))
    ckpts.seconds = time.perf_counter() - t2 + build_s / 2
    return cards, ckpts


def generate_scenes(out: Path, n: int, seed: int = 0, extra: tuple[str, ...] = ()) -> list[Path]:
    """n scenes of the default generator config in ``out`` (in-process, no previews)."""
    from hydra import compose, initialize_config_dir

    from sim_datagen.run import run

    conf = Path(__file__).resolve().parents[2] / "conf"
    with initialize_config_dir(config_dir=str(conf), version_base="1.3"):
        cfg = compose(
            config_name="datagen",
            overrides=[f"out={out}", f"n_scenes={n}", f"seed={seed}", "progress=false", "preview=0", *extra],
        )
    run(cfg)
    return sorted(out.glob("scene_*"))


def _grasp_reader():
    """helper A's ``datasets.grasp_data.scene_targets``, once it is committed (None before)."""
    import subprocess

    root = Path(__file__).resolve().parents[2]
    tracked = subprocess.run(
        ["git", "ls-files", "--error-unmatch", "datasets/grasp_data.py"], cwd=root, capture_output=True
    ).returncode == 0
    if not tracked:
        return None
    from datasets.grasp_data import scene_targets

    return lambda d: scene_targets(d, with_pixels=True, depth=True)


def scenes(work: Path) -> list[Row]:
    """depth PNGs, images and meta.json, through every reader of a scene folder."""
    from datasets.labelme import load_labelme
    from datasets.scene_io import read_depth_png, read_meta, read_rgb_png
    from datasets.sr_data import load_scene_pairs
    from evaluation.reliability import scene_cases
    from sim_datagen.preview import load_scene

    t0 = time.perf_counter()
    good = generate_scenes(work / "gen", 3, seed=5, extra=("min_drugs=3", "max_drugs=5"))
    gen_s = time.perf_counter() - t0
    root = work / "scenes"
    root.mkdir()
    good_copies = [scene_cases.copy_scene(g, root, i) for i, g in enumerate(good)]
    cases = scene_cases.build(good[0], root)
    meta0 = json.loads((good[0] / "meta.json").read_text())
    hw = (meta0["height"], meta0["width"])
    grasp_reader = _grasp_reader()

    def index(d: Path) -> int:
        return int(d.name.split("_")[1])

    def by_file(case) -> object:
        f = case.scene / case.file
        if case.file == "depth.png":
            return lambda: read_depth_png(f, hw)
        if case.file == "meta.json":
            return lambda: read_meta(f)
        lr_hw = (hw[0] // 2, hw[1] // 2) if case.file == "rgb_lr.png" else hw
        return lambda: read_rgb_png(f, lr_hw)

    readers = {  # key: (label, function of a case -> callable, files it reads)
        "scene": ("datasets.scene_io", by_file, ("depth.png", "rgb.png", "rgb_lr.png", "meta.json")),
        "preview": ("sim_datagen.preview.load_scene", lambda c: lambda: load_scene(root, index(c.scene)),
                    ("depth.png", "rgb.png", "meta.json")),
        "labelme": ("datasets.labelme (imagePath, load_image)",
                    lambda c: lambda: load_labelme(c.scene / f"{c.scene.name}.json", load_image=True), ("rgb.png",)),
    }
    if grasp_reader is not None:
        readers["grasp"] = ("datasets.grasp_data.scene_targets (helper A)",
                            lambda c: lambda: grasp_reader(c.scene), ("depth.png", "rgb.png", "meta.json"))
    rows = {
        "depth.png": Row("1 readers: depth PNGs"),
        "rgb.png": Row("1 readers: images"),
        "rgb_lr.png": None,
        "meta.json": Row("1 readers: meta.json"),
    }
    rows["rgb_lr.png"] = rows["rgb.png"]
    grasp_row = Row("1 readers: depth/images/meta.json via helper A's grasp_data")  # A's file: reported, not fixed

    def signature(d: Path) -> tuple:
        s = load_scene(root, index(d))
        return (s["rgb"].tobytes(), s["depth"].tobytes(), s["inst"].tobytes(), json.dumps(s["meta"]))

    ref = {d.name: signature(d) for d in good_copies}
    before = fingerprint(root)
    t1 = time.perf_counter()
    for key, (label, make, files) in readers.items():
        expect_key = "scene" if key == "preview" else key
        for case in cases:
            if case.file not in files:
                continue
            names = (case.scene.name,)
            out = classify(make(case), names)
            target = grasp_row if key == "grasp" else rows[case.file]
            tally(target, f"{label} {case.name}", out, case.expected(expect_key))
    # the SR pairs reader is a batch over a split file: bad scenes must be skipped by name, good ones loaded
    split_root = work / "sr_split"
    (split_root / "splits").mkdir(parents=True)
    ids = [d.name for d in good_copies] + [c.scene.name for c in cases if c.file in ("rgb.png", "rgb_lr.png")]
    for d in ids:
        (split_root / d).symlink_to(root / d)
    (split_root / "splits" / "train.txt").write_text("\n".join(ids))
    try:
        pairs, report = load_scene_pairs(split_root, "train", 2)
        skipped = " ".join(report.skipped)
        for case in cases:
            if case.file not in ("rgb.png", "rgb_lr.png"):
                continue
            out = Outcome("error", "skipped by name") if case.scene.name in skipped else Outcome("accepted")
            tally(rows["rgb.png"], f"datasets.sr_data.load_scene_pairs {case.name}", out, case.expected("sr"))
        n_good = len(good_copies)
        ref_pairs = load_scene_pairs_good(good_copies, load_scene_pairs, work)
        if not all(np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1]) for a, b in zip(pairs[:n_good], ref_pairs)):
            rows["rgb.png"].lost_or_modified += 1
            rows["rgb.png"].failures.append("sr_data: the good scenes' pairs changed in the batch with bad scenes")
    except Exception as e:  # noqa: BLE001
        rows["rgb.png"].crashes += 1
        rows["rgb.png"].failures.append(f"sr_data.load_scene_pairs over the batch: {type(e).__name__}: {e}"[:300])
    lost = [d.name for d in good_copies if signature(d) != ref[d.name]]
    after = fingerprint(root)
    case_s = time.perf_counter() - t1
    out_rows = [rows["depth.png"], rows["rgb.png"], rows["meta.json"]] + ([grasp_row] if grasp_reader else [])
    for r in out_rows:
        if lost:
            r.lost_or_modified += len(lost)
            r.failures.append(f"{r.part}: good scenes {lost} read differently after the bad cases")
        _check_disk(r, before, after)
        r.seconds = (gen_s + case_s) / len(out_rows)
        names = [v[0] for k, v in readers.items() if (k == "grasp") == (r is grasp_row)]
        r.notes.append("readers: " + ", ".join(names) + (
            ", datasets.sr_data.load_scene_pairs (images)" if r is rows["rgb.png"] else ""))
        if grasp_reader is None:
            r.notes.append("helper A's datasets/grasp_data.py is not committed yet: its readers were not run")
    return out_rows


def load_scene_pairs_good(good: list[Path], load_scene_pairs, work: Path):
    d = work / "sr_good"
    (d / "splits").mkdir(parents=True)
    for g in good:
        (d / g.name).symlink_to(g)
    (d / "splits" / "train.txt").write_text("\n".join(g.name for g in good))
    return load_scene_pairs(d, "train", 2)[0]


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
