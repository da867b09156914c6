"""Seeded train/val/test split files, 7:2:1 like the paper (600 photos -> 420/120/60).

    python -m datasets.splits root=<folder> [seed=0] [ratios=0.7,0.2,0.1]

writes ``<folder>/splits/{train,val,test}.txt`` (one id per line, sorted) for a user's LabelMe folder; the ids
are the LabelMe JSON stems (``root/*.json`` or the scene layout ``root/<id>/<id>.json``). The split depends only
on the set of ids, the ratios and the seed: the ids are sorted, then shuffled with numpy's PCG64 seeded RNG.
"""

from __future__ import annotations

import hashlib
import math
import os
import sys
import tempfile
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path

import numpy as np

from datasets.errors import ConfigError, DataError
from datasets.labelme import find_labelme_files

SPLIT_NAMES = ("train", "val", "test")
DEFAULT_RATIOS = (0.7, 0.2, 0.1)


def split_counts(n: int, ratios: Sequence[float] = DEFAULT_RATIOS) -> list[int]:
    """Sizes that sum to n: floor(n * ratio), the leftover to the largest remainders (ties: earlier split)."""
    ratios = _check_ratios(ratios)
    exact = [n * r for r in ratios]
    counts = [math.floor(x + 1e-9) for x in exact]
    by_remainder = sorted(range(len(ratios)), key=lambda i: (-(exact[i] - counts[i]), i))
    for i in by_remainder[: n - sum(counts)]:
        counts[i] += 1
    return counts


def make_splits(
    ids: Iterable[str], ratios: Sequence[float] = DEFAULT_RATIOS, seed: int = 0
) -> dict[str, list]:
    """ids -> {"train": [...], "val": [...], "test": [...]}, each sorted; deterministic in (set of ids, ratios, seed)."""
    ids = sorted(str(i) for i in ids)
    dupes = sorted({i for i, j in zip(ids, ids[1:]) if i == j})
    if dupes:
        raise DataError(f"split ids must be unique; repeated: {dupes[:5]}")
    counts = split_counts(len(ids), ratios)
    order = np.random.default_rng(seed).permutation(len(ids))
    splits, start = {}, 0
    for name, count in zip(SPLIT_NAMES, counts):
        splits[name] = sorted(ids[i] for i in order[start : start + count])
        start += count
    return splits


def write_splits(root: str | os.PathLike, splits: Mapping[str, Sequence[str]]) -> dict[str, Path]:
    """Write ``root/splits/<name>.txt`` for each split: all to temp files first, then os.replace each."""
    out_dir = Path(root) / "splits"
    out_dir.mkdir(parents=True, exist_ok=True)
    staged = []
    try:
        for name, ids in splits.items():
            bad = [i for i in ids if not i or any(c in i for c in "\r\n")]
            if bad:
                raise DataError(f"split {name!r}: ids must be non-empty single-line strings, got {bad[:3]!r}")
            fd, tmp = tempfile.mkstemp(prefix=f".{name}.", suffix=".tmp", dir=out_dir)
            staged.append((Path(tmp), out_dir / f"{name}.txt"))
            with os.fdopen(fd, "w", encoding="utf-8") as f:
                f.write("".join(f"{i}\n" for i in ids))
        for tmp, final in staged:
            os.replace(tmp, final)
    finally:
        for tmp, _ in staged:
            tmp.unlink(missing_ok=True)
    return {name: out_dir / f"{name}.txt" for name in splits}


def read_split(root: str | os.PathLike, name: str) -> list[str]:
    """The ids of ``root/splits/<name>.txt`` (blank lines ignored)."""
    path = Path(root) / "splits" / f"{name}.txt"
    if not path.is_file():
        raise DataError(f"{path} not found; write the splits with: python -m datasets.splits root={root}")
    return [line.strip() for line in path.read_text(encoding="utf-8").splitlines() if line.strip()]


def labelme_ids(root: str | os.PathLike) -> list[str]:
    """The sorted LabelMe JSON stems of a folder (DataError if it is missing or has none)."""
    root = Path(root)
    if not root.is_dir():
        raise DataError(f"root={root}: no such folder; pass the folder of your LabelMe images + JSON")
    stems = [p.stem for p in find_labelme_files(root)]
    if not stems:
        raise DataError(f"root={root}: no LabelMe .json files found; label the images with labelme first")
    if len(set(stems)) != len(stems):
        raise DataError(f"root={root}: two LabelMe files share a name ({sorted(stems)[:5]}...); rename one")
    return sorted(stems)


def _check_ratios(ratios: Sequence[float]) -> list[float]:
    try:
        ratios = [float(r) for r in ratios]
    except (TypeError, ValueError):
        raise ConfigError(
            f"ratios={ratios!r}: give three numbers for train,val,test, e.g. 0.7,0.2,0.1"
        ) from None
    if len(ratios) != len(SPLIT_NAMES) or min(ratios) < 0 or abs(sum(ratios) - 1) > 1e-6:
        raise ConfigError(f"ratios={ratios}: need 3 non-negative numbers (train,val,test) summing to 1")
    return ratios


def _parse_args(argv: Sequence[str]) -> dict:
    args = {"seed": "0", "ratios": ",".join(map(str, DEFAULT_RATIOS))}
    for arg in argv:
        key, sep, value = arg.partition("=")
        if not sep or key not in ("root", "seed", "ratios"):
            raise ConfigError(
                f"unknown argument {arg!r}; usage: python -m datasets.splits root=<folder> seed=0"
            )
        args[key] = value
    if "root" not in args:
        raise ConfigError("missing root=<folder>; usage: python -m datasets.splits root=<folder> seed=0")
    try:
        seed = int(args["seed"])
    except ValueError:
        raise ConfigError(f"seed={args['seed']!r}: must be an integer") from None
    ratios = _check_ratios(args["ratios"].strip("[]()").split(","))
    return {"root": Path(args["root"]), "seed": seed, "ratios": ratios}


def main(argv: Sequence[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if any(a in ("-h", "--help") for a in argv):
        print(__doc__.strip())
        return 0
    try:
        args = _parse_args(argv)
        splits = make_splits(labelme_ids(args["root"]), args["ratios"], args["seed"])
        paths = write_splits(args["root"], splits)
    except (DataError, ConfigError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    sizes = ", ".join(f"{name} {len(ids)}" for name, ids in splits.items())
    print(f"wrote {paths['train'].parent}/{{{','.join(splits)}}}.txt: {sizes} (seed {args['seed']})")
    return 0


def split_files_digest(root: str | os.PathLike) -> str:
    """12 hex digits of SHA-256 over the data set's ``catalog.yaml`` and split lists: the data version of a
    model card (with the root and the counts the data module adds)."""
    root = Path(root)
    h = hashlib.sha256()
    for f in [root / "catalog.yaml", *(root / "splits" / f"{s}.txt" for s in SPLIT_NAMES)]:
        if f.is_file():
            h.update(f.read_bytes())
    return h.hexdigest()[:12]


if __name__ == "__main__":
    sys.exit(main())
