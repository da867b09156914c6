"""sim_datagen: end-to-end generation, the label contract, reproducibility, sharding, crash safety."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import cv2
import numpy as np
import pytest
from hydra import compose, initialize_config_dir

from datasets.errors import ConfigError
from sim_datagen.grasps import GRASP_LABELS_VERSION

ROOT = Path(__file__).resolve().parent.parent
CONF = str(ROOT / "conf")
SCENE_FILES = {"rgb.png", "rgb_lr.png", "depth.png", "meta.json"}
INSTANCE_KEYS = {
    "group_id", "class", "class_id", "pose", "visible_px", "amodal_px", "completeness", "on_top", "bbox_xyxy", "grasps",
}  # fmt: skip
GRASP_KEYS = {
    "center_px", "angle_rad", "width_px", "width_m", "jaw_size_px", "jaw_size_m", "mode", "depth_m",
    "collision_free", "on_top",
}  # fmt: skip


def make_cfg(tmp: Path, *overrides: str):
    with initialize_config_dir(config_dir=CONF, version_base="1.3"):
        return compose(
            config_name="datagen", overrides=[f"out={tmp}", "progress=false", "preview=0", *overrides]
        )


@pytest.fixture(scope="module")
def three_scenes(tmp_path_factory):
    from sim_datagen.run import run

    out = tmp_path_factory.mktemp("synth")
    cfg = make_cfg(out, "n_scenes=3", "preview=2", "min_drugs=4", "max_drugs=8", "seed=3")
    summary = run(cfg)
    return out, cfg, summary


@pytest.fixture(scope="module")
def generator(tmp_path_factory):
    from sim_datagen.generate import SceneGenerator

    cfg = make_cfg(tmp_path_factory.mktemp("gen"))
    gen = SceneGenerator(cfg)
    yield gen
    gen.close()


def test_catalog_matches_design():
    from sim_datagen.catalog import CLASS_NAMES, load_catalog

    cat = load_catalog()
    assert CLASS_NAMES == ("Yun", "Amo", "Yin", "Lia", "Ban", "Hyd", "Niu", "Ory", "VE", "Cel")
    by = {d.short: d for d in cat}
    assert by["Yun"].shape == "cylinder" and by["Yun"].size_mm == (35, 75)
    assert by["Lia"].shape == "box" and by["Lia"].size_mm == (125, 70, 30)
    assert all(d.mass_kg > 0 for d in cat)
    assert all(sorted(d.size_mm)[1] <= 75 for d in cat if d.shape == "box")  # graspable lying flat


def test_bad_catalog_names_field(tmp_path):
    from sim_datagen.catalog import load_catalog

    bad = tmp_path / "cat.yaml"
    bad.write_text("drugs:\n  - {short: X, name: X, shape: sphere, size_mm: [1, 2], mass_kg: 0.1}\n")
    with pytest.raises(ConfigError, match=r"drugs\[0\]\.shape"):
        load_catalog(bad)


def test_cell_mjcf_uses_measured_contact_settings():
    import mujoco

    from sim_datagen.catalog import load_catalog
    from sim_datagen.cell import Placement, cell_mjcf

    cat = load_catalog()
    xml = cell_mjcf([Placement(cat[1], (0, 0, 0.05)), Placement(cat[0], (0.1, 0, 0.05))])
    model = mujoco.MjModel.from_xml_string(xml)
    assert model.opt.timestep == 0.002 and model.opt.impratio == 10
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    assert model.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC
    g = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "drug_1_geom")
    assert model.geom_condim[g] == 6 and np.allclose(model.geom_friction[g], [0.5, 0.005, 0.001])
    assert math.isclose(model.body_mass[model.geom_bodyid[g]], cat[1].mass_kg, rel_tol=1e-6)
    assert np.allclose(model.geom_size[g], [0.0475, 0.025, 0.01])


def test_three_scenes_end_to_end(three_scenes):
    out, cfg, summary = three_scenes
    ids = [f"scene_{i:06d}" for i in range(3)]
    assert sorted(p.name for p in out.glob("scene_*")) == ids
    for sid in ids:
        folder = out / sid
        assert SCENE_FILES | {f"{sid}.json"} == {p.name for p in folder.iterdir()}
        rgb = cv2.imread(str(folder / "rgb.png"))
        assert rgb.shape == (480, 640, 3)
        assert cv2.imread(str(folder / "rgb_lr.png")).shape == (240, 320, 3)
        depth = cv2.imread(str(folder / "depth.png"), cv2.IMREAD_UNCHANGED)
        assert depth.dtype == np.uint16 and depth.shape == (480, 640)
        valid = depth[depth > 0]
        assert 550 < np.median(valid) < 700  # the tray floor ~0.65 m below the camera
    splits = {n: (out / "splits" / f"{n}.txt").read_text().split() for n in ("train", "val", "test")}
    assert sorted(sum(splits.values(), [])) == ids
    assert (out / "catalog.yaml").is_file()
    assert cv2.imread(str(out / "contact_sheet.png")) is not None
    rerun_cli = Path(sys.executable).with_name("rerun")
    if rerun_cli.exists():
        proc = subprocess.run(
            [str(rerun_cli), "rrd", "verify", str(out / "preview.rrd")], capture_output=True, timeout=60
        )
        assert proc.returncode == 0, proc.stderr
    else:
        assert (out / "preview.rrd").stat().st_size > 0
    assert not list(out.glob(".tmp_*"))


def test_meta_schema_and_camera(three_scenes):
    out, _, _ = three_scenes
    from sim_datagen.catalog import CLASS_NAMES
    from sim_datagen.render import project

    meta = json.loads((out / "scene_000000" / "meta.json").read_text())
    assert set(meta) == {"scene_id", "seed", "width", "height", "camera", "tray", "grasp_labels", "instances"}
    assert meta["grasp_labels"] == GRASP_LABELS_VERSION
    assert meta["scene_id"] == "scene_000000" and (meta["width"], meta["height"]) == (640, 480)
    K, T = np.array(meta["camera"]["K"]), np.array(meta["camera"]["T_world_cam"])
    assert K.shape == (3, 3) and abs(K[0, 0] - 615) < 1 and abs(K[1, 1] - 615) < 1 and K[0, 2] == 320
    assert T.shape == (4, 4) and abs(T[2, 3] - 0.65) < 0.02 and T[2, 2] < -0.99  # looking down
    assert meta["camera"]["depth_unit"] == "mm"
    assert len(meta["instances"]) >= 4
    for inst in meta["instances"]:
        assert set(inst) == INSTANCE_KEYS
        assert CLASS_NAMES[inst["class_id"]] == inst["class"]
        p = np.array(inst["pose"]["position_m"])
        u, v, z = project(p[None], K, T)[0]
        assert 0 <= u < 640 and 0 <= v < 480 and 0.5 < z < 0.7
        for g in inst["grasps"]:
            assert set(g) == GRASP_KEYS and g["mode"] in ("symmetric", "unconstrained")
            assert 0 <= g["angle_rad"] < math.pi and 0 < g["width_m"] <= 0.085


def test_label_contract(three_scenes):
    out, cfg, _ = three_scenes
    from sim_datagen.generate import SceneGenerator

    gen = SceneGenerator(cfg)
    try:
        scenes = [gen.generate(i) for i in range(3)]
    finally:
        gen.close()
    for scene in scenes:
        # the in-memory scene equals what was written
        assert json.loads((out / scene.scene_id / "meta.json").read_text()) == json.loads(
            json.dumps(scene.meta)
        )
        shapes = scene.labelme["shapes"]
        for s in shapes:
            pts = np.array(s["points"])
            assert (pts >= 0).all() and (pts[:, 0] <= 639).all() and (pts[:, 1] <= 479).all()
            assert s["shape_type"] == "polygon" and len(pts) >= 3
        for inst in scene.meta["instances"]:
            k = inst["group_id"]
            mask = scene.instance_map == k
            assert inst["visible_px"] == int(mask.sum())
            assert inst["visible_px"] <= inst["amodal_px"]
            assert math.isclose(inst["completeness"], inst["visible_px"] / inst["amodal_px"])
            raster = np.zeros(mask.shape, np.uint8)
            polys = [np.round(s["points"]).astype(np.int32) for s in shapes if s["group_id"] == k]
            assert all(s["label"] == inst["class"] for s in shapes if s["group_id"] == k)
            cv2.fillPoly(raster, polys, 1)
            if inst["visible_px"] > 300:
                inter = (raster.astype(bool) & mask).sum()
                union = (raster.astype(bool) | mask).sum()
                assert inter / union > 0.9, (scene.scene_id, k, inter / union)
                ys, xs = np.nonzero(mask)
                assert inst["bbox_xyxy"] == [xs.min(), ys.min(), xs.max() + 1, ys.max() + 1]
            for g in inst["grasps"]:
                u, v = g["center_px"]
                assert mask[int(round(v)), int(round(u))] and mask[int(v), int(u)], (
                    "grasp centre off its instance"
                )
            amodal = scene.amodal[k - 1]
            assert inst["amodal_px"] == int(amodal.sum()) and not (mask & ~amodal).any()
            covered = amodal & (scene.instance_map > 0) & ~mask
            assert inst["on_top"] == (
                inst["visible_px"] > 0 and covered.sum() <= cfg.labels.on_top_tolerance_px
            )


def test_labelme_loads_with_labelme(three_scenes):
    from labelme._label_file import LabelFile

    out, _, _ = three_scenes
    for folder in sorted(out.glob("scene_*")):
        doc = json.loads((folder / f"{folder.name}.json").read_text())
        lf = LabelFile(filename=str(folder / f"{folder.name}.json"))
        assert len(lf.shapes) == len(doc["shapes"]) > 0
        assert doc["imagePath"] == "rgb.png" and doc["imageData"] is None and doc["flags"] == {}
        assert (doc["imageHeight"], doc["imageWidth"]) == (480, 640)


def test_completeness_isolated_and_covered(generator):
    s2 = math.sqrt(0.5)
    lying = (s2, s2, 0.0, 0.0)  # cylinder axis horizontal
    alone = generator.generate(0, drops=[(1, (0.0, 0.0, 0.015), (1, 0, 0, 0))])  # Amo lying flat
    inst = alone.meta["instances"][0]
    assert inst["completeness"] == 1.0 and inst["on_top"]
    assert any(g["collision_free"] and g["on_top"] for g in inst["grasps"])
    # Niu (small cylinder) lying across the middle of a Yin box
    pile = generator.generate(1, drops=[(2, (0.0, 0.0, 0.021), (1, 0, 0, 0)), (6, (0.0, 0.0, 0.056), lying)])
    yin, niu = pile.meta["instances"]
    assert niu["pose"]["position_m"][2] > 0.04, "Niu should rest on top of Yin"
    assert yin["completeness"] < 1.0 and not yin["on_top"]
    assert niu["completeness"] == 1.0 and niu["on_top"]
    # a grasp across Yin right next to Niu collides; Niu's own grasps are on top
    assert niu["grasps"] and all(g["on_top"] for g in niu["grasps"])


def test_grasps_blocked_by_a_touching_neighbour(generator):
    # two Amo boxes side by side, 5 mm apart across their narrow side: no jaw fits between them
    flat = (1, 0, 0, 0)
    scene = generator.generate(3, drops=[(1, (0.0, 0.0275, 0.011), flat), (1, (0.0, -0.0275, 0.011), flat)])
    for inst in scene.meta["instances"]:
        assert inst["grasps"] and inst["on_top"]
        assert not any(g["collision_free"] for g in inst["grasps"]), "a jaw would land on the neighbour"


def test_upright_cylinder_is_unconstrained(generator):
    scene = generator.generate(2, drops=[(7, (0.0, 0.0, 0.04), (1, 0, 0, 0))])  # Ory standing
    grasps = scene.meta["instances"][0]["grasps"]
    assert grasps and all(g["mode"] == "unconstrained" for g in grasps)
    assert len({round(g["angle_rad"], 3) for g in grasps}) > 1


def test_reproducible_and_shard_independent(tmp_path):
    from sim_datagen.run import run

    run(make_cfg(tmp_path / "a", "n_scenes=3", "max_drugs=4", "seed=5"))
    for shard in (0, 1):  # the same set, written by two shards in reverse order
        run(
            make_cfg(
                tmp_path / "b", "n_scenes=3", "max_drugs=4", "seed=5", f"shard_id={1 - shard}", "num_shards=2"
            )
        )
    for i in range(3):
        sid = f"scene_{i:06d}"
        for name in ("meta.json", f"{sid}.json"):
            assert (tmp_path / "a" / sid / name).read_bytes() == (tmp_path / "b" / sid / name).read_bytes()
    for split in ("train", "val", "test"):
        assert (tmp_path / "a" / "splits" / f"{split}.txt").read_text() == (
            tmp_path / "b" / "splits" / f"{split}.txt"
        ).read_text()


def test_bad_config_one_line_error(tmp_path):
    from sim_datagen.run import validate

    with pytest.raises(ConfigError, match=r"^min_drugs"):
        validate(make_cfg(tmp_path, "min_drugs=5", "max_drugs=2"))
    with pytest.raises(ConfigError, match=r"^preview: must be an integer, got '1\*16'"):
        validate(make_cfg(tmp_path, "preview=1*16"))
    with pytest.raises(ConfigError, match=r"^lowres\.scale: must be a number"):
        validate(make_cfg(tmp_path, "lowres.scale=half"))
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(ConfigError, match=r"^out: "):
        validate(make_cfg(blocker / "sub"))
    proc = subprocess.run(
        [sys.executable, "-m", "sim_datagen", f"out={tmp_path / 'o'}", "min_drugs=5", "max_drugs=2",
         f"hydra.run.dir={tmp_path / 'hydra'}"],
        cwd=ROOT, capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines()[-1].startswith("error: min_drugs")


def _complete(folder: Path) -> bool:
    return SCENE_FILES | {f"{folder.name}.json"} <= {p.name for p in folder.iterdir()}


def test_resume_after_sigkill(tmp_path):
    from sim_datagen.run import run

    out = tmp_path / "crash"
    out.mkdir()
    stale = out / ".tmp_scene_000003_otherhost_12345"
    stale.mkdir()
    (stale / "rgb.png").write_bytes(b"half")
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.Popen(
        [sys.executable, "-m", "sim_datagen", f"out={out}", "n_scenes=40", "progress=false", "preview=0",
         f"hydra.run.dir={tmp_path / 'hydra'}"],
        cwd=ROOT, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip
    try:
        deadline = time.time() + 60
        while time.time() < deadline and len(list(out.glob("scene_*"))) < 2:
            time.sleep(0.05)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
    written = list(out.glob("scene_*"))
    assert 2 <= len(written) < 40, "the run should have been killed mid-way"
    assert all(_complete(f) for f in written), "a visible scene folder is incomplete"
    summary = run(make_cfg(out, "n_scenes=6"))
    assert summary["generated"] == max(0, 6 - sum(1 for f in written if int(f.name[6:]) < 6))
    assert sorted(int(f.name[6:]) for f in out.glob("scene_*") if int(f.name[6:]) < 6) == list(range(6))
    assert not list(out.glob(".tmp_*")), "stale temp folders must be cleaned"
    assert all(_complete(f) for f in out.glob("scene_*"))


def test_unsettled_scenes_are_reported_not_written(tmp_path):
    from sim_datagen.run import run

    summary = run(
        make_cfg(tmp_path, "n_scenes=2", "min_drugs=3", "settle.max_sim_s=0.31", "settle.max_redraws=0")
    )
    assert summary["failed"] == [0, 1] and summary["generated"] == 0
    assert not list(tmp_path.glob("scene_*")) and not list(tmp_path.glob(".tmp_*"))


def test_refuses_to_mix_configs_in_one_data_set(tmp_path):
    from sim_datagen.run import run

    run(make_cfg(tmp_path, "n_scenes=1", "max_drugs=2"))
    run(make_cfg(tmp_path, "n_scenes=2", "max_drugs=2", "preview=1"))  # run-only keys may change
    with pytest.raises(ConfigError, match=r"^out: .*max_drugs"):
        run(make_cfg(tmp_path, "n_scenes=2", "max_drugs=3"))


def test_joblib_multirun_fills_one_data_set(tmp_path):
    out = tmp_path / "sharded"
    cmd = [
        sys.executable, "-m", "sim_datagen", "-m", f"out={out}", "n_scenes=4", "max_drugs=3", "preview=2",
        "progress=false", "shard_id=range(0,2)", "num_shards=2", "hydra/launcher=joblib", "hydra.launcher.n_jobs=2",
        f"hydra.sweep.dir={tmp_path / 'sweep'}",
    ]  # fmt: skip
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=180)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert sorted(p.name for p in out.glob("scene_*")) == [f"scene_{i:06d}" for i in range(4)]
    ids = sum(((out / "splits" / f"{n}.txt").read_text().split() for n in ("train", "val", "test")), [])
    assert sorted(ids) == [f"scene_{i:06d}" for i in range(4)]
    assert (out / "contact_sheet.png").is_file() and (out / "preview.rrd").is_file()


def test_depth_noise_toggle(generator):
    from omegaconf import OmegaConf

    from sim_datagen.generate import SceneGenerator

    cfg = OmegaConf.merge(generator.cfg, {"depth_noise": {"enabled": False}})
    clean_gen = SceneGenerator(cfg)
    try:
        drops = [(1, (0.0, 0.0, 0.011), (1, 0, 0, 0))]
        clean = clean_gen.generate(4, drops=drops)
    finally:
        clean_gen.close()
    noisy = generator.generate(4, drops=drops)
    T = np.array(clean.meta["camera"]["T_world_cam"])
    top_mm = 1000 * (T[2, 3] - 0.02)  # Amo is 20 mm high, camera looks straight down (within jitter)
    v, u = np.argwhere(clean.instance_map == 1).mean(0).round().astype(int)
    assert abs(int(clean.depth_mm[v, u]) - top_mm) < 6
    assert (clean.depth_mm > 0).all()
    assert (noisy.depth_mm == 0).any() and (noisy.depth_mm != clean.depth_mm).mean() > 0.3


def test_public_api_generate_and_write(three_scenes, tmp_path):
    from sim_datagen.generate import generate_scene, write_scene

    out, cfg, _ = three_scenes
    scene = generate_scene(cfg, 1)
    folder = write_scene(scene, tmp_path)
    assert folder == tmp_path / "scene_000001"
    assert (folder / "meta.json").read_bytes() == (out / "scene_000001" / "meta.json").read_bytes()
