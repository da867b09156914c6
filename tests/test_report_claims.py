"""The claims section: verdict rules on hand-made numbers, the claims file's contract, the shipped claims file."""

import math

import pytest

from datasets.errors import ConfigError
from evaluation.reports.claims import Claim, check, judge, load_claims, render
from evaluation.reports.paper_measures import READERS


def claim(**kw) -> Claim:
    base = {"id": "c", "source": "Table 9", "text": "a number", "paper": 90.0, "measure": "sec.value"}
    return Claim(**(base | kw))


@pytest.mark.parametrize(
    "rule,tol,paper,ours,met",
    [
        ("at_least", 1.0, 90.0, 89.0, True),  # within the tolerance below
        ("at_least", 1.0, 90.0, 88.9, False),
        ("at_least", 0.0, 90.0, 95.0, True),  # better is reproduced
        ("at_most", 0.0, 0.45, 0.44, True),  # a time: lower is better
        ("at_most", 0.0, 0.45, 0.46, False),
        ("within", 10.0, 25.0, 36.0, False),
        ("within", 10.0, 25.0, 15.0, True),
        ("same_sign", 0.0, 3.7, 0.2, True),  # a gain: the direction, not the size
        ("same_sign", 0.0, 3.7, -0.2, False),
        ("same_sign", 0.5, 3.7, 0.2, False),  # below the stated floor
        ("true", 1.0, True, False, False),
    ],
)
def test_rules(rule, tol, paper, ours, met):
    ok, text = check(claim(rule=rule, tol=tol, paper=paper), ours)
    assert ok is met and text


def test_verdicts_reproduced_not_reproduced_not_comparable_not_measured():
    c = claim(rule="at_least", tol=1.0)
    assert judge(c, {"sec.value": 89.5}, {})["verdict"] == "reproduced"
    assert judge(c, {"sec.value": 80.0}, {})["verdict"] == "not reproduced"
    nc = judge(claim(comparable=False, reason="GPU vs CPU"), {"sec.value": 95.0}, {})
    assert nc["verdict"] == "not comparable: GPU vs CPU" and nc["check"].endswith("met")  # the check still shown
    missing = judge(c, {}, {"sec": "section not run: models/iaffga.onnx"})
    assert missing["verdict"] == "not measured: section not run: models/iaffga.onnx" and missing["ours"] is None
    assert judge(c, {"sec.value": math.nan}, {})["verdict"].startswith("not measured")
    out_of_scope = judge(claim(measure=None, comparable=False, reason="not built"), {}, {})
    assert out_of_scope["verdict"] == "not comparable: not built"


def test_bad_claims_files_name_the_entry(tmp_path):
    bad = tmp_path / "c.yaml"
    bad.write_text("claims:\n  - {id: x, source: T, text: t, paper: 1, measure: a.b, rule: bigger}\n")
    with pytest.raises(ConfigError, match=r"claims\[0\] \(x\).*rule 'bigger'"):
        load_claims(bad)
    bad.write_text("claims:\n  - {id: x, source: T, text: t, paper: 1, measure: a.b, comparable: false}\n")
    with pytest.raises(ConfigError, match="needs a reason"):
        load_claims(bad)
    bad.write_text("tables:\n  t: {source: T, text: '{col}', columns: [a, b], rows: {r: [1]}, measure: 'x.{col}'}\n")
    with pytest.raises(ConfigError, match=r"tables.t.rows.r: 1 values for 2 columns"):
        load_claims(bad)
    with pytest.raises(ConfigError, match="does not exist"):
        load_claims(tmp_path / "none.yaml")


def test_shipped_claims_cover_the_paper_and_name_known_sections():
    claims = load_claims()
    by_id = {c.id: c for c in claims}
    # the paper's headline numbers are stored once, where they come from
    assert by_id["t3_iaffga_acc"].paper == 90.2 and by_id["t3_affga_acc"].paper == 88.7
    assert by_id["t3_iaffga_fps"].paper == 57.2 and not by_id["t3_iaffga_fps"].comparable
    assert by_id["t4_full_time"].paper == 0.45 and by_id["t5_max_time"].paper == 2.38
    assert by_id["table2_ablation.YOLO-EASB.VE"].paper == 95.8
    assert sum(c.id.startswith("table5_per_drug.learned.") for c in claims) == 10
    sections = {m.split(".")[0] for c in claims if (m := c.measure)}
    assert sections <= set(READERS) | {"seg", "ablation", "sr"}  # seg/ablation/sr: the keys of their sections


def test_render_collapses_out_of_scope_tables_and_labels_smoke():
    rows = [judge(c, {}, {}) for c in load_claims() if c.id.startswith("table1_other_models.")]
    md = render(rows, smoke=True)
    assert "SMOKE RUN" in md and "(60 numbers)" in md and md.count("\n| Table 1 |") == 1


def test_a_measure_whose_optional_input_is_missing_says_which_input_not_the_section():
    """A section that ran without an optional input (the grasp study's runs, the original SRCNN) names that
    input for the measures it could not make; a more specific entry wins over a shorter prefix."""
    c = claim(measure="grasp.study.affga.acc", rule="at_least")
    missing = {"grasp.study": "not made: runs not finished", "grasp.study.affga": "not made: no AFFGA run"}
    assert judge(c, {}, missing)["verdict"] == "not measured: not made: no AFFGA run"
    assert judge(claim(measure="grasp.study.iaffga.acc"), {}, missing)["verdict"].endswith("runs not finished")
    assert "ran but produced no" in judge(claim(measure="grasp.acc"), {}, missing)["verdict"]
    assert judge(claim(measure="grasp.studyx"), {}, missing)["verdict"].startswith("not measured: the section ran")
