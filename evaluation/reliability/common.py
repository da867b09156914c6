"""Shared pieces of the reliability suite: one row of the table, case outcomes, disk fingerprints."""

from __future__ import annotations

import hashlib
import json
import os
import time
import warnings
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path

# An error is "clear" when it is one of the project's user-error types (DataError and ConfigError are
# ValueErrors, PlanningError too) or a FileNotFoundError, and its message names the file. Raw library errors
# that happen to be ValueErrors are not clear: they name no file and say nothing about what to do.
RAW_LIBRARY_ERRORS = ("JSONDecodeError", "UnicodeDecodeError", "Error")  # binascii.Error is plain "Error"


@dataclass
class Row:
    """One line of the table. ``failures`` lists every case that crashed, was unclear or silently accepted."""

    part: str
    cases: int = 0
    clear_errors: int = 0
    warnings: int = 0
    accepted: int = 0  # valid variants (BOM, unicode names, ...) that loaded, as they should
    crashes: int = 0  # an unhandled exception, an error naming no file, a bad input loaded silently
    lost_or_modified: int = 0  # good items that no longer load, or load differently; files changed on disk
    seconds: float = 0.0
    status: str = "ran"  # "ran", "not built", "not built yet", "skipped"
    notes: list[str] = field(default_factory=list)
    failures: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return self.status != "ran" or (self.crashes == 0 and self.lost_or_modified == 0)

    def add(self, other: Row) -> None:
        for k in ("cases", "clear_errors", "warnings", "accepted", "crashes", "lost_or_modified", "seconds"):
            setattr(self, k, getattr(self, k) + getattr(other, k))
        self.notes += other.notes
        self.failures += other.failures


@dataclass
class Outcome:
    kind: str  # "error" (clear), "warning" (naming the file), "accepted", "unclear", "crash"
    message: str = ""


def classify(fn: Callable[[], object], names: Iterable[str]) -> Outcome:
    """Run ``fn`` and say how it ended; ``names`` are the strings (file names) a clear message must contain."""
    names = [n for n in names if n]
    named = lambda msg: any(n in msg for n in names)  # noqa: E731
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            fn()
        except (KeyboardInterrupt, SystemExit):
            raise
        except BaseException as e:  # noqa: BLE001 - this is what the suite is looking for
            msg = f"{type(e).__name__}: {e}"
            clear_type = (isinstance(e, ValueError) or type(e) is FileNotFoundError) and (
                type(e).__name__ not in RAW_LIBRARY_ERRORS
            )
            if clear_type and named(str(e)):
                return Outcome("error", msg[:300])
            return Outcome("crash" if not clear_type else "unclear", msg[:300])
    texts = [str(w.message) for w in caught]
    if any(named(t) for t in texts):
        return Outcome("warning", next(t for t in texts if named(t))[:300])
    return Outcome("accepted", "; ".join(t[:100] for t in texts[:2]))


def tally(row: Row, case: str, outcome: Outcome, expect: str) -> None:
    """Count ``outcome`` into ``row``. ``expect``: "reject" (must end in a clear error or a warning),
    "accept" (a valid variant: must load, a warning is fine) or "any" (clear error, warning or load)."""
    row.cases += 1
    ok_kinds = {"reject": ("error", "warning"), "accept": ("accepted", "warning"), "any": ("error", "warning", "accepted")}
    if outcome.kind in ok_kinds[expect]:
        row.clear_errors += outcome.kind == "error"
        row.warnings += outcome.kind == "warning"
        row.accepted += outcome.kind == "accepted"
        return
    row.crashes += 1
    what = {"accepted": "loaded silently", "error": "rejected a valid variant"}.get(outcome.kind, outcome.kind)
    row.failures.append(f"{row.part} / {case}: {what}: {outcome.message}")


def fingerprint(root: Path) -> dict[str, str]:
    """SHA-256 of every file under ``root`` (relative path -> hex digest); folders as "<dir>"."""
    out = {}
    for dirpath, dirnames, filenames in os.walk(root):
        for d in dirnames:
            out[os.path.relpath(os.path.join(dirpath, d), root)] = "<dir>"
        for f in filenames:
            p = os.path.join(dirpath, f)
            if os.path.islink(p) or not os.path.isfile(p):
                out[os.path.relpath(p, root)] = "<special>"
                continue
            h = hashlib.sha256()
            with open(p, "rb") as fh:
                for chunk in iter(lambda: fh.read(1 << 20), b""):
                    h.update(chunk)
            out[os.path.relpath(p, root)] = h.hexdigest()
    return out


def changed_files(before: dict[str, str], after: dict[str, str]) -> list[str]:
    keys = sorted(set(before) | set(after))
    return [k for k in keys if before.get(k) != after.get(k)]


class Timer:
    def __enter__(self):
        self.t0 = time.perf_counter()
        return self

    def __exit__(self, *exc):
        self.s = time.perf_counter() - self.t0


def dump(obj) -> str:
    return json.dumps(obj, indent=1, default=str)
