"""The clear-the-tray loop (inference.episode): class check, orders, faults. Fast tests run the real pipeline,
IK and 3-5-3 planning on a kinematic stand-in of the cell (tests/fake_cell.py); the slow ones on the MuJoCo
cell (inference.sim.cell.SimCell)."""

import numpy as np
import pytest
from fake_cell import FakeCell
from omegaconf import OmegaConf

from inference.episode import EpisodeRunner
from inference.orders import Order
from inference.run import build_pipeline, load_config

PILE = [("Amo", 0.05, 0.0, 0.3), ("Ban", -0.1, 0.05, 1.2), ("Cel", 0.12, -0.08, -0.4)]


def _runner(cell, overrides=()):
    cfg = load_config(["perception=oracle", "record=false", *overrides])
    pipe = build_pipeline(cfg, cell, cell.layout)
    log = []
    return EpisodeRunner(cell, pipe, OmegaConf.to_container(cfg, resolve=True), log=log.append), log


def test_clears_the_tray():
    cell = FakeCell(PILE)
    runner, log = _runner(cell)
    res = runner.run(0)
    assert res.end == "tray_empty" and res.successes == res.attempts == 3 and res.removed == 3
    assert all(a["plan"]["transfer"]["duration_s"] > 0 for a in log)


def test_class_check_rejects_a_wrong_drug():
    """The perception believes drug 2 is an Amo; the lifted drug is a Ban: it never goes into the box."""
    cell = FakeCell([("Ban", 0.05, 0.0, 0.3)], lie={1: "Amo"})
    runner, log = _runner(cell)
    res = runner.run(0, order_text="Amo:1")
    assert log[0]["cause"] == "wrong_class" and log[0]["held_class"] == "Ban" and not log[0]["success"]
    assert cell.objects_in_box() == [] and res.wrong_in_box == 0
    assert cell.objects_in_tray() == [1]  # carried back to the tray
    assert res.unfilled == {"Amo": 1}


def test_the_jaw_gap_renames_a_misnamed_drug_and_only_when_one_class_fits():
    """Learned perception's Niuhuang-seen-as-Vitamin-E case: the closed jaws measure the drug; the name changes only
    when the perceived class's sizes do not explain the gap and exactly one other class of its shape does."""
    cell = FakeCell([("Cel", 0.05, 0.0, 0.3)], lie={1: "Amo"}, true_gaps=True)  # a Cel (55 mm wide) seen as Amo
    runner, log = _runner(cell)
    pipe = runner.pipe
    assert pipe.class_from_jaw_gap("VE", 0.0240)[0] == "VE"  # oracle perception: off
    pipe.jaw_class_check = True  # (what perception=learned sets from grasp.jaw_class_check)
    assert pipe.class_from_jaw_gap("VE", 0.02404)[0] == "Niu"  # 25 mm cylinder: the cell's measured 24.04 mm
    assert pipe.class_from_jaw_gap("Niu", 0.02404) == ("Niu", "")
    assert pipe.class_from_jaw_gap("VE", 0.02922) == ("VE", "")  # 30 mm: measured 29.22 mm
    assert pipe.class_from_jaw_gap("VE", 0.0450)[0] == "VE"  # no cylinder is 45.7 mm: leave the name
    assert pipe.class_from_jaw_gap("Amo", 0.0593)[0] == "Amo"  # 60 mm: Ban AND Hyd fit, so no re-name
    assert pipe.class_from_jaw_gap("Amo", float("nan"))[0] == "Amo"
    assert pipe.class_from_jaw_gap("Amo", 0.0543) == ("Amo", "")  # Cel's 55 mm, but boxes are not re-named ...
    pipe.jaw_class_shapes = ("box", "cylinder")  # ... unless grasp.jaw_class_shapes includes them
    assert pipe.class_from_jaw_gap("Amo", 0.0543)[0] == "Cel"
    res = runner.run(0)
    a = log[0]
    assert a["success"] and a["perceived_class"] == "Amo" and a["target_class"] == "Cel" == a["held_class"]
    assert abs(a["jaw_gap_m"] - 0.0543) < 1e-9 and res.successes == 1
    from inference.report import _renamed

    slipped = {"perceived_class": "Niu", "target_class": "VE", "held_class": None}
    wrong = {"perceived_class": "Yun", "target_class": "VE", "held_class": "Ban"}
    assert _renamed([a, slipped, wrong, {"target_class": "Amo"}]).startswith("1/2 (of 3 re-named")
    assert _renamed([{"target_class": "Amo"}]) == "none re-named"
    # the referee's class check still decides an order: a Cel is not an Amo, whatever the jaws said
    cell2 = FakeCell([("Cel", 0.05, 0.0, 0.3)], lie={1: "Amo"}, true_gaps=True)
    runner2, log2 = _runner(cell2)
    runner2.pipe.jaw_class_check = True
    runner2.pipe.jaw_class_shapes = ("box", "cylinder")
    res2 = runner2.run(0, order_text="Amo:1")
    assert log2[0]["cause"] == "wrong_class" and cell2.objects_in_box() == [] and res2.unfilled == {"Amo": 1}


def test_order_that_cannot_be_filled_is_reported():
    cell = FakeCell(PILE)
    runner, log = _runner(cell)
    res = runner.run(0, order_text="Amo:2,Ban:1")
    assert res.end == "order_unfillable"
    assert res.unfilled == {"Amo": 1}
    assert sorted(cell.instance_classes()[g] for g in cell.objects_in_box()) == ["Amo", "Ban"]  # no Cel taken
    assert any(a["kind"] == "perception" for a in log)


def test_order_parsing():
    order = Order.parse("Amo:2, Ban:1", ["Amo", "Ban", "Cel"])
    assert order.requested == {"Amo": 2, "Ban": 1} and order.wants("Amo") and not order.wants("Cel")
    order.add("Amo")
    assert "NOT filled" in order.describe() and order.unfilled() == {"Amo": 1, "Ban": 1}
    assert Order.parse(None, ["Amo"]) is None
    with pytest.raises(ValueError, match="unknown drug class 'Xyz'"):
        Order.parse("Xyz:1", ["Amo"])
    with pytest.raises(ValueError, match="not an integer"):
        Order.parse("Amo:two", ["Amo"])


def test_faults_are_recorded_and_never_crash_the_loop():
    """Every fault at 50 %: each failure has its cause, the loop ends by its protocol, never by an exception."""
    causes, fired = set(), set()
    for seed in range(6):
        cell = FakeCell(PILE)
        runner, log = _runner(cell, ["faults=all10", *[f"faults.{k}=0.5" for k in
                                                       ("ik", "plan", "slip", "depth", "model_empty", "collision")]])
        runner.faults.rng = np.random.default_rng(seed)
        res = runner.run(seed)
        assert res.loop_errors == 0 and res.end in ("tray_empty", "two_failures", "nothing_graspable", "max_attempts")
        for a in log:
            assert a["success"] or a["cause"], a
            causes.add(a["cause"])
            fired |= set(a["faults"])
    assert {"ik_failure", "plan_infeasible", "model_returned_nothing", "bad_depth"} <= causes
    assert fired >= {"ik", "plan", "depth", "model_empty"}


@pytest.mark.slow
def test_oracle_episode_on_the_mujoco_cell(tmp_path):
    from inference.run import run

    cfg = load_config(["perception=oracle", f"out={tmp_path}", "episodes=1", "seed=3", "progress=false"])
    run(cfg)
    from inference.report import read_jsonl

    ep = read_jsonl(tmp_path / "episodes.jsonl")[0]
    assert ep["n_objects"] == 10 and ep["loop_errors"] == 0
    assert ep["removed"] >= 8 and ep["successes"] >= 8
    assert (tmp_path / "summary.md").read_text().count("Table 5") == 1
    assert list((tmp_path / "rrd").glob("*.rrd"))
    grasps = [a for a in read_jsonl(tmp_path / "attempts.jsonl") if a["kind"] == "grasp" and a["success"]]
    assert grasps and all(a["truth"]["group"] == a["held_group"] for a in grasps)  # the forensics name the drug held


@pytest.mark.slow
def test_faulted_episode_on_the_mujoco_cell(tmp_path):
    from inference.report import read_jsonl
    from inference.run import run

    cfg = load_config(["perception=oracle", f"out={tmp_path}", "episodes=2", "seed=0", "faults=all10",
                       "record=false", "progress=false"])
    run(cfg)
    eps = read_jsonl(tmp_path / "episodes.jsonl")
    attempts = read_jsonl(tmp_path / "attempts.jsonl")
    assert len(eps) == 2 and all(e["loop_errors"] == 0 for e in eps)
    assert all(a["success"] or a["cause"] for a in attempts)


def test_top_level_n_drugs_reaches_the_loop():
    """``python -m inference n_drugs=5``: the loop budgets 2 * 5 + 5 attempts (it once kept the default 10)."""
    runner, _ = _runner(FakeCell(PILE), ["n_drugs=5"])
    assert runner.n_drugs == 5 and runner.max_attempts == 15


def test_a_grasp_that_missed_is_not_tried_again():
    """The first close misses: the next attempt uses another candidate, not the same grasp (which would miss
    the same way on a real cell); with one candidate per drug it moves on to another drug."""
    cell = FakeCell(PILE, misses=1)
    runner, log = _runner(cell)
    res = runner.run(0)
    assert log[0]["cause"] == "grasp_missed" and log[1]["success"]
    assert np.linalg.norm(cell.closes[1][:2] - cell.closes[0][:2]) > 0.015
    assert res.end == "tray_empty" and res.removed == 3


class _KnockedOutCell(FakeCell):
    """The second release knocks the first drug out of the box onto the table (as a set-down shove does)."""

    def open_gripper(self, width_m=None):
        super().open_gripper(width_m)
        if len(self.objects_in_box()) == 2 and self.objs[1]["where"] == "box":
            self.objs[1]["where"], self.objs[1]["pos"] = "table", np.array([-0.6, -0.2, 0.01])


def test_a_placed_drug_knocked_out_of_the_box_is_reported_lost_and_not_a_success(tmp_path):
    """Success is judged at the release; a drug that ends on the table is listed in ``lost`` (placed first),
    and the summary counts it against the grasp success."""
    import json
    from dataclasses import asdict

    from inference.report import summarise

    cell = _KnockedOutCell(PILE)
    runner, log = _runner(cell)
    res = runner.run(0)
    assert res.successes == 3 and res.removed == 2 and res.end == "tray_empty"
    assert res.lost == [["Amo", -0.6, -0.2, 0.01, True]]
    ep = {**asdict(res), "type": "episode"}
    (tmp_path / "episodes.jsonl").write_text(json.dumps(ep) + "\n")
    (tmp_path / "attempts.jsonl").write_text("".join(json.dumps(a) + "\n" for a in log))
    text = summarise(tmp_path, ["Amo", "Ban", "Cel"])
    assert "| 1 / 1; 2/3 = 66.7 % |" in text


@pytest.mark.parametrize("to_park", [False, True])
def test_a_slip_over_the_tray_recovers_to_the_park_pose_beside_it(to_park):
    """``episode.recover_to_park``: a drug lost during the lift-off leaves the arm over the tray; it recovers to the
    push's park pose beside the tray (out of the camera's view, nearer the next grasp; the default), not on to
    the place pose in the box (false)."""
    cell = FakeCell([("Amo", 0.05, 0.0, 0.3)])
    only_slip = [f"faults.{k}=0.0" for k in ("ik", "plan", "depth", "model_empty", "collision")]
    runner, log = _runner(cell, ["faults=all10", *only_slip, "faults.slip=1.0", "episode.max_consecutive_failures=1",
                                 f"episode.recover_to_park={str(to_park).lower()}"])
    res = runner.run(0)
    assert log[0]["cause"] == "slip_drop" and res.loop_errors == 0 and len(log) == 1
    assert log[0]["detail"].endswith(("the lift-off", "the rise"))
    m, push = runner.motion, runner.push
    tcp = (m.T_world_base @ m.kin.forward(runner.robot.state().q))[:3, 3]
    park = np.array([tcp[0], push.park_y_m, m.floor_z + push.park_height_m])
    if to_park:
        np.testing.assert_allclose(tcp, park, atol=1e-3)
        assert not m.among_drugs(runner.robot.state().q)
    else:  # carried on to the place pose in the box, where the next capture happens
        assert m.in_box(runner.robot.state().q)
