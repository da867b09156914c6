"""Seeded 7:2:1 splits: sizes, determinism, files, and the CLI's one-line errors."""

import subprocess
import sys
from pathlib import Path

import pytest

from datasets.errors import ConfigError, DataError
from datasets.splits import main, make_splits, read_split, split_counts, write_splits

ROOT = Path(__file__).resolve().parents[1]


def test_600_ids_split_420_120_60_disjoint_and_complete():
    ids = [f"photo_{i:04d}" for i in range(600)]
    splits = make_splits(ids, seed=0)
    assert [len(splits[k]) for k in ("train", "val", "test")] == [420, 120, 60]
    assert sorted(sum(splits.values(), [])) == ids
    assert all(v == sorted(v) for v in splits.values())


def test_split_is_deterministic_in_the_set_of_ids_and_the_seed():
    ids = [f"s{i}" for i in range(50)]
    a = make_splits(ids, seed=3)
    assert make_splits(list(reversed(ids)), seed=3) == a
    assert make_splits(ids, seed=4) != a


@pytest.mark.parametrize(
    "n, expected", [(0, [0, 0, 0]), (1, [1, 0, 0]), (7, [5, 1, 1]), (10, [7, 2, 1]), (601, [421, 120, 60])]
)
def test_split_counts(n, expected):
    assert split_counts(n) == expected and sum(expected) == n


def test_bad_ratios_and_duplicate_ids():
    for ratios in ((0.7, 0.3), (0.5, 0.5, 0.5), (1.2, -0.1, -0.1), ("a", 0, 0)):
        with pytest.raises(ConfigError, match="ratios"):
            make_splits(["a", "b"], ratios=ratios)
    with pytest.raises(DataError, match=r"repeated: \['a'\]"):
        make_splits(["a", "b", "a"])


def test_write_and_read_back(tmp_path):
    splits = make_splits([f"x{i}" for i in range(10)])
    paths = write_splits(tmp_path, splits)
    assert paths["val"] == tmp_path / "splits" / "val.txt"
    assert {k: read_split(tmp_path, k) for k in splits} == splits
    assert not list((tmp_path / "splits").glob(".*"))  # no temp files left
    with pytest.raises(
        DataError, match=r"splits/nope\.txt not found; write the splits with: python -m datasets\.splits"
    ):
        read_split(tmp_path, "nope")


def test_cli_writes_splits_for_a_labelme_folder(tmp_path, capsys):
    for i in range(20):
        (tmp_path / f"img_{i:02d}.json").write_text("{}")  # ids are the JSON stems; content is not read
    assert main([f"root={tmp_path}", "seed=0"]) == 0
    assert "train 14, val 4, test 2 (seed 0)" in capsys.readouterr().out
    expected = make_splits([f"img_{i:02d}" for i in range(20)], seed=0)
    assert {k: read_split(tmp_path, k) for k in expected} == expected


@pytest.mark.parametrize(
    "args, expected",
    [
        (["root={missing}"], "error: root={missing}: no such folder"),
        (["root={empty}"], "error: root={empty}: no LabelMe .json files found"),
        (["root={empty}", "sed=1"], "error: unknown argument 'sed=1'"),
        (["seed=1"], "error: missing root=<folder>"),
        (["root={empty}", "seed=x"], "error: seed='x': must be an integer"),
    ],
)
def test_cli_errors_are_one_line(tmp_path, capsys, args, expected):
    names = {"missing": tmp_path / "missing", "empty": tmp_path}
    assert main([a.format(**names) for a in args]) == 2
    err = capsys.readouterr().err
    assert err.startswith(expected.format(**names)) and err.count("\n") == 1


def test_module_entry_point(tmp_path):
    (tmp_path / "a.json").write_text("{}")
    run = subprocess.run(
        [sys.executable, "-m", "datasets.splits", f"root={tmp_path / 'nope'}"],
        cwd=ROOT,
        capture_output=True,
        text=True,
    )
    assert (
        run.returncode == 2
        and run.stderr.strip().startswith("error: root=")
        and "\n" not in run.stderr.strip()
    )
    run = subprocess.run(
        [sys.executable, "-m", "datasets.splits", f"root={tmp_path}"],
        cwd=ROOT,
        capture_output=True,
        text=True,
    )
    assert run.returncode == 0 and read_split(tmp_path, "train") == ["a"]
