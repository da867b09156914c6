"""report=paper / report=quick: the missing-input contract (fast) and the whole smoke report end to end (in
`make test`, so the report code cannot rot: ~1.5 min on a quiet 2-core machine)."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir

ROOT = Path(__file__).resolve().parents[1]


def paper_cfg(tmp_path, *overrides):
    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        return compose("eval", overrides=["report=paper", f"paths.root_dir={ROOT}", f"report_dir={tmp_path}/rd",
                                          f"report.out={tmp_path}/paper", *overrides])  # fmt: skip


def test_missing_inputs_are_named_with_their_commands_and_claims_read_not_measured(tmp_path):
    from evaluation.reports.paper import run

    empty = tmp_path / "no_models"
    empty.mkdir()
    cfg = paper_cfg(
        tmp_path, f"report.data_root={tmp_path}/no_data", f"report.models_dir={empty}", "report.train_studies=false",
        "report.order=[segmentation,seg_ablation,framework,picking,planner]",
        "report.sections.picking.perceptions=[learned]",
        "report.sections.planner.problems=1", "report.sections.planner.seeds=1", "report.sections.planner.ablation=false",
        "report.sections.planner.other_constraint=false", "report.sections.planner.toppra=false",
        "report.sections.planner.timing_repeats=1",
    )  # fmt: skip
    md = run(cfg).read_text()
    assert "SMOKE" not in md
    # every section without inputs says what is missing and how to make it
    assert md.count("**Not run: its inputs are missing.**") == 4
    assert f"`{empty}/yolo_easb.onnx` + `yolo_easb.json` (segmenter): `make weights, or: python -m training model=yolo_easb" in md
    assert f"python -m sim_datagen out={tmp_path}/no_data n_scenes=3000 seed=0" in md
    assert "finished ablation runs ['yolov5_s0', 'yolov5_s1'" in md and "report.order=[seg_ablation]" in md
    assert "perception=learned not run: model card(s) not found" in md
    # the planner ran: its claims carry verdicts computed from its numbers
    claims = {r["id"]: r for r in json.loads((tmp_path / "paper" / "claims.json").read_text())["claims"]}
    assert claims["fig12_constraints"]["verdict"] in ("reproduced", "not reproduced")
    assert claims["fig12_constraints"]["ours"] is not None
    assert claims["t3_iaffga_acc"]["verdict"] == "not measured: section `grasp` not in report.order"
    assert claims["t4_full_acc"]["verdict"].startswith("not measured: section not run: ")
    assert claims["table1_yolo_easb.YOLO-EASB.VE"]["verdict"].startswith("not measured: section not run: ")
    assert claims["table1_other_models.YOLACT.Yun"]["verdict"].startswith("not comparable")


def test_unknown_section_is_a_config_error(tmp_path):
    from datasets.errors import ConfigError
    from evaluation.reports.paper import run

    with pytest.raises(ConfigError, match=r"report.order: unknown section\(s\) \['table9'\]"):
        run(paper_cfg(tmp_path, "report.order=[table9]"))


def test_quick_report_end_to_end(tmp_path):
    """python -m evaluation report=quick: every section runs on tiny data and untrained models (~2 min)."""
    env = os.environ | {"OMP_NUM_THREADS": "1", "HYDRA_FULL_ERROR": "1"}
    out = tmp_path / "quick"
    proc = subprocess.run(
        [sys.executable, "-m", "evaluation", "report=quick", f"report.out={out}", f"report_dir={tmp_path}/rd",
         "torch_threads=1"], cwd=ROOT, env=env, capture_output=True, text=True, timeout=900,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    md = (out / "paper.md").read_text()
    assert md.startswith("# PharmaGrasp") and "**SMOKE RUN (report=quick)**" in md
    for section in ("segmentation", "seg_ablation", "grasp", "super_resolution", "framework", "planner", "picking"):
        assert f"(#{section}) | ok |" in md, section
    for figure in ("framework/framework.png", "super_resolution/sr_crops.png", "segmentation/overlays.png"):
        assert (out / figure).is_file() and f"]({figure})" in md, figure
    assert list((out / "planner").glob("*.png")), "the planner's Fig. 12 plots"
    claims = json.loads((out / "claims.json").read_text())
    assert claims["measured"]["planner.feasible"] in (True, False) and "framework.paper.acc" in claims["measured"]
    assert not any(r["verdict"].startswith("not measured: section") for r in claims["claims"])  # every section ran


def test_curve_flattening_from_metrics_csv(tmp_path):
    from evaluation.reports.paper_measures import curve_status

    def run(name, values):
        d = tmp_path / name
        d.mkdir()
        rows = ["epoch,train/loss,val/mask_map50"] + [f"{i},0.5," for i in range(2)]
        rows += [f"{i},,{v}" for i, v in enumerate(values)]  # validation rows interleaved with training rows
        (d / "metrics.csv").write_text("\n".join(rows) + "\n")
        return d

    out = curve_status([run("flat", [0.5, 0.52, 0.523]), run("moving", [0.3, 0.4]), run("once", [0.2]),
                        tmp_path / "none"], tol=0.005)  # fmt: skip
    assert [r["flat"] for r in out] == ["yes", "no (still moving)", "unknown (one validation)",
                                        "unknown (no metrics.csv)"]  # fmt: skip
    assert out[0]["change"] == "+0.0030" and out[0]["n"] == 3
    # a scored run from git holds only its eval.json (.gitignore): the curve comes from its val_curve
    scored = tmp_path / "scored"
    scored.mkdir()
    (scored / "eval.json").write_text(json.dumps({"map50": 0.9, "val_curve": [0.88, 0.91, 0.912]}))
    (row,) = curve_status([scored], tol=0.005)
    assert row["flat"] == "yes" and row["n"] == 3 and row["last"] == "0.9120"
