"""Property-based fuzzing of the LabelMe reader (hypothesis): random LabelMe-like documents, from valid ones
with odd values to arbitrary JSON in any field. Property: ``load_labelme`` either loads the file (possibly with
a LabelmeWarning naming it) or raises a DataError naming it; never anything else, and never a change on disk."""

from __future__ import annotations

import json
import tempfile
import time
import warnings
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from evaluation.reliability.common import Row, classify

LABELS = ("Amo", "Ban", "Yun", "Aspirin", "", "\u963f\u83ab")
SHAPE_TYPES = ("polygon", "rectangle", "circle", "oriented_rectangle", "mask", "point", "line", "linestrip",
               "points", "hexagon", "", None)  # fmt: skip

json_leaf = st.one_of(
    st.none(), st.booleans(), st.integers(-(2**70), 2**70),
    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=8),
)  # fmt: skip
any_json = st.recursive(json_leaf, lambda c: st.lists(c, max_size=4) | st.dictionaries(st.text(max_size=5), c, max_size=4),
                        max_leaves=12)  # fmt: skip
def mostly(valid, *odd):
    """``valid`` 7 times in 8, else one of ``odd`` (hypothesis has no weights: a draw picks the branch)."""
    other = st.one_of(*odd)
    return st.integers(0, 7).flatmap(lambda i: valid if i < 7 else other)


coord = mostly(st.floats(-20, 90, allow_nan=False), st.integers(-50, 120), st.floats(allow_nan=True, allow_infinity=True),
               st.sampled_from([1e308, -1e308, 1e12]), any_json)  # fmt: skip
point = mostly(st.tuples(coord, coord).map(list), any_json, st.lists(coord, max_size=3))
points = mostly(st.lists(point, min_size=1, max_size=7), any_json)
shape = st.fixed_dictionaries(
    {"label": mostly(st.sampled_from(LABELS[:3]), st.sampled_from(LABELS), any_json), "points": points,
     "shape_type": mostly(st.sampled_from(SHAPE_TYPES[:4]), st.sampled_from(SHAPE_TYPES), any_json)},
    optional={"group_id": mostly(st.none() | st.integers(0, 4), any_json), "mask": any_json, "flags": any_json},
)  # fmt: skip
document = st.fixed_dictionaries(
    {"shapes": mostly(st.lists(shape, max_size=5), any_json),
     "imagePath": mostly(st.just("base.png"), st.text(max_size=10), any_json)},
    optional={"imageHeight": mostly(st.just(48), st.integers(-5, 10**6), any_json),
              "imageWidth": mostly(st.just(64), st.integers(-5, 10**6), any_json),
              "imageData": st.one_of(st.none(), st.text(max_size=20), any_json),
              "version": any_json, "flags": any_json},
)  # fmt: skip


def run_fuzz(n: int = 500, seed: int = 0, row: Row | None = None) -> Row:
    """``n`` hypothesis examples; each one is a case of the row (crashes are collected, not raised)."""
    from datasets.labelme import load_labelme
    from evaluation.reliability.common import fingerprint
    from evaluation.reliability.labelme_cases import base_image, png_bytes

    row = row or Row("1 readers: LabelMe hypothesis fuzzer")
    t0 = time.perf_counter()
    tmp = Path(tempfile.mkdtemp(prefix="labelme_fuzz_"))
    (tmp / "base.png").write_bytes(png_bytes(base_image()))
    counter = {"i": 0}

    @settings(max_examples=n, deadline=None, derandomize=True, database=None,
              suppress_health_check=list(HealthCheck))  # fmt: skip
    @given(document, st.booleans())
    def prop(doc, load_image):
        counter["i"] += 1
        p = tmp / f"fuzz_{counter['i']:05d}.json"
        p.write_text(json.dumps(doc, allow_nan=True))
        before = fingerprint(tmp)
        with warnings.catch_warnings():
            out = classify(lambda: load_labelme(p, load_image=load_image), [p.name])
        row.cases += 1
        if out.kind in ("error", "warning", "accepted"):
            row.clear_errors += out.kind == "error"
            row.warnings += out.kind == "warning"
            row.accepted += out.kind == "accepted"
        else:
            row.crashes += 1
            if len(row.failures) < 10:
                row.failures.append(f"fuzz {p.name}: {out.kind}: {out.message} <- {json.dumps(doc)[:200]}")
        if fingerprint(tmp) != before:
            row.lost_or_modified += 1
        p.unlink()

    prop()
    row.seconds += time.perf_counter() - t0
    row.notes.append(f"hypothesis: {row.cases} generated LabelMe documents (derandomized), seed-free and repeatable")
    return row
