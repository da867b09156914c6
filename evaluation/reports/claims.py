"""The claims section: every number the paper states (``conf/claims/paper.yaml``) beside ours, with a verdict
computed from the measured value by the claim's rule, never typed by hand.

Verdicts: ``reproduced`` / ``not reproduced`` (the rule on ours against the paper's number); ``not comparable``
(the paper's setting differs: real photos, a real robot, a GPU, a comparator this project does not train; the
rule's outcome is still shown as a check); ``not measured`` (the report did not produce the number: the section's
missing input is named).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from omegaconf import OmegaConf

from datasets.errors import ConfigError

RULES = ("at_least", "at_most", "within", "same_sign", "true")
CLAIMS_FILE = Path(__file__).resolve().parents[2] / "conf" / "claims" / "paper.yaml"


@dataclass
class Claim:
    id: str
    source: str
    text: str
    paper: float | bool
    measure: str | None
    rule: str = "at_least"
    tol: float = 1.0
    unit: str = ""
    comparable: bool = True
    reason: str = ""


def load_claims(path: str | Path | None = None) -> list[Claim]:
    """The claims of ``path`` (default conf/claims/paper.yaml): ``claims`` entries and ``tables`` expanded to one
    claim per (row, column) cell. A missing field or an unknown rule is a ConfigError naming the entry."""
    path = Path(path or CLAIMS_FILE)
    if not path.is_file():
        raise ConfigError(f"claims file {path} does not exist")
    raw = OmegaConf.to_container(OmegaConf.load(path), resolve=True)
    defaults = raw.get("defaults", {})
    reasons = raw.get("reasons", {})
    out: list[Claim] = []

    def make(entry: dict, where: str) -> Claim:
        e = {**defaults, **entry}
        missing = [k for k in ("id", "source", "text", "paper") if k not in e]
        if missing:
            raise ConfigError(f"{path}: {where}: missing field(s) {missing}")
        if e.setdefault("rule", "at_least") not in RULES:
            raise ConfigError(f"{path}: {where}: rule {e['rule']!r} is not one of {RULES}")
        if not e.get("comparable", True) and not e.get("reason"):
            raise ConfigError(f"{path}: {where}: comparable: false needs a reason")
        e["reason"] = reasons.get(e.get("reason", ""), e.get("reason", ""))
        known = Claim.__dataclass_fields__
        return Claim(**{k: v for k, v in e.items() if k in known})

    for name, t in (raw.get("tables") or {}).items():
        cols = [str(c) for c in t["columns"]]
        for row, values in t["rows"].items():
            if len(values) != len(cols):
                raise ConfigError(f"{path}: tables.{name}.rows.{row}: {len(values)} values for {len(cols)} columns")
            for col, v in zip(cols, values):
                entry = {k: t[k] for k in ("rule", "tol", "unit", "comparable", "reason") if k in t}
                measure = t.get("measure")
                entry |= {"id": f"{name}.{row}.{col}", "source": t["source"], "paper": v,
                          "text": t["text"].format(row=row, col=col),
                          "measure": measure.format(row=row, col=col) if measure else None}  # fmt: skip
                out.append(make(entry, f"tables.{name}.rows.{row}"))
    for i, entry in enumerate(raw.get("claims") or []):
        out.append(make(entry, f"claims[{i}] ({entry.get('id', '?')})"))
    ids = [c.id for c in out]
    dup = sorted({i for i in ids if ids.count(i) > 1})
    if dup:
        raise ConfigError(f"{path}: duplicate claim ids {dup}")
    return out


def check(claim: Claim, ours) -> tuple[bool, str]:
    """(met, the rule written out with the numbers) of ``claim``'s rule on the measured value ``ours``."""
    p, tol = claim.paper, float(claim.tol)
    if claim.rule == "true":
        return bool(ours), f"ours is {bool(ours)}"
    ours, p = float(ours), float(p)
    if claim.rule == "at_least":
        return ours >= p - tol, f"{ours:.4g} >= {p:.4g} - {tol:g}"
    if claim.rule == "at_most":
        return ours <= p + tol, f"{ours:.4g} <= {p:.4g} + {tol:g}"
    if claim.rule == "within":
        return abs(ours - p) <= tol, f"|{ours:.4g} - {p:.4g}| <= {tol:g}"
    ok = ours * p > 0 and abs(ours) >= tol if p else False  # same_sign
    return ok, f"sign({ours:+.4g}) = sign({p:+.4g})" + (f", |ours| >= {tol:g}" if tol else "")


def judge(claim: Claim, measured: dict, missing: dict[str, str]) -> dict:
    """One claims-table row: ours, the check and the verdict."""
    row = {"id": claim.id, "source": claim.source, "text": claim.text, "paper": claim.paper, "unit": claim.unit}
    ours = measured.get(claim.measure) if claim.measure else None
    if ours is None or (isinstance(ours, float) and math.isnan(ours)):
        if claim.measure is None:
            what = claim.reason or "no measurement defined"
            row.update(ours=None, check="", verdict=f"not comparable: {what}" if not claim.comparable else
                       f"not measured: {what}")  # fmt: skip
        else:
            # the most specific entry: a measure the section could not make, else the whole section
            known = [k for k in missing if claim.measure == k or claim.measure.startswith(k + ".")]
            why = missing[max(known, key=len)] if known else (
                f"the section ran but produced no `{claim.measure}` (e.g. no test instance)")  # fmt: skip
            row.update(ours=None, check="", verdict=f"not measured: {why}")
        return row
    ok, text = check(claim, ours)
    row.update(ours=ours, check=f"{text}: {'met' if ok else 'not met'}")
    row["verdict"] = ("reproduced" if ok else "not reproduced") if claim.comparable else (
        f"not comparable: {claim.reason}")  # fmt: skip
    return row


def judge_all(claims: list[Claim], measured: dict, missing: dict[str, str]) -> list[dict]:
    return [judge(c, measured, missing) for c in claims]


def _fmt(v) -> str:
    if v is None:
        return "-"
    if isinstance(v, bool):
        return str(v)
    return f"{v:.3g}" if abs(float(v)) < 10 else f"{v:.1f}"


def counts(rows: list[dict]) -> dict[str, int]:
    out: dict[str, int] = {}
    for r in rows:
        k = r["verdict"].split(":")[0]
        out[k] = out.get(k, 0) + 1
    return out


def render(rows: list[dict], smoke: bool = False) -> str:
    """The claims table (Markdown), grouped by source, with the verdict counts first."""
    n = counts(rows)
    lines = [
        "## Claims: the paper's numbers beside ours",
        "",
        "Each verdict is computed by the claim's rule (conf/claims/paper.yaml) from the measured value. "
        + " · ".join(f"**{k}**: {v}" for k, v in sorted(n.items())),
        "",
    ]
    if smoke:
        lines += ["> SMOKE RUN (report=quick): untrained models, tiny data. These verdicts test the report code "
                  "and say nothing about the paper.", ""]  # fmt: skip
    lines += ["| source | claim | paper | ours | check | verdict |", "|---|---|---:|---:|---|---|"]
    collapsed: dict[str, list[dict]] = {}  # a table of comparators this project does not build: one line
    for r in rows:
        table = r["id"].split(".")[0] if r["id"].count(".") >= 2 else None
        if table and r["ours"] is None and r["verdict"].startswith("not comparable"):
            if table not in collapsed:
                collapsed[table] = []
                lines.append(f"@@{table}")
            collapsed[table].append(r)
            continue
        unit = f" {r['unit']}" if r["unit"] and r["unit"] not in ("%",) else ""
        lines.append(
            f"| {r['source']} | {r['text']} | {_fmt(r['paper'])}{unit} | {_fmt(r['ours'])} | {r['check']} "
            f"| {r['verdict']} |"
        )
    for table, rs in collapsed.items():
        models = list(dict.fromkeys(r["id"].split(".")[1] for r in rs))
        text = f"{', '.join(models)} ({len(rs)} numbers)"
        lines[lines.index(f"@@{table}")] = f"| {rs[0]['source']} | {text} | - | - |  | {rs[0]['verdict']} |"
    return "\n".join(lines) + "\n"
