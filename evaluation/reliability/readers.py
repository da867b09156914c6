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
