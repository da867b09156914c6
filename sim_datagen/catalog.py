"""The drug catalog: the 10 classes of DESIGN.md with real package dimensions, mass, friction and colours.

The catalog lives in config (``conf/sim/catalog.yaml``); the order of its entries is the class-id order.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from pathlib import Path

import yaml

from datasets.errors import ConfigError

DEFAULT_CATALOG = Path(__file__).resolve().parent.parent / "conf" / "sim" / "catalog.yaml"
GRIPPER_STROKE_MM = 85.0
SHAPES = ("box", "cylinder")


@dataclass(frozen=True)
class DrugSpec:
    """One drug class. ``size_mm`` is [length, width, height] for a box, [diameter, height] for a cylinder."""

    short: str
    name: str
    shape: str
    size_mm: tuple[float, ...]
    mass_kg: float
    friction: tuple[float, float, float] = (0.5, 0.005, 0.001)
    body: tuple[int, int, int] = (240, 240, 240)
    accent: tuple[int, int, int] = (200, 40, 40)
    text: tuple[int, int, int] = (20, 20, 20)
    cap: tuple[int, int, int] | None = None
    extra: dict = field(default_factory=dict)

    @property
    def half_extents_m(self) -> tuple[float, float, float]:
        """Half sizes along the body axes (x, y, z); for a cylinder z is its axis."""
        if self.shape == "box":
            length, width, height = self.size_mm
            return (length / 2000, width / 2000, height / 2000)
        diameter, height = self.size_mm
        return (diameter / 2000, diameter / 2000, height / 2000)

    @property
    def bounding_radius_m(self) -> float:
        return float(sum(h * h for h in self.half_extents_m) ** 0.5)

    def to_dict(self) -> dict:
        out = asdict(self)
        out.pop("extra")
        out["size_mm"] = list(self.size_mm)
        out["friction"] = list(self.friction)
        for key in ("body", "accent", "text", "cap"):
            if out[key] is not None:
                out[key] = list(out[key])
        if out["cap"] is None:
            out.pop("cap")
        return out


def _parse(entry: dict, where: str) -> DrugSpec:
    known = {"short", "name", "shape", "size_mm", "mass_kg", "friction", "body", "accent", "text", "cap"}
    missing = [k for k in ("short", "name", "shape", "size_mm", "mass_kg") if k not in entry]
    if missing:
        raise ConfigError(
            f"{where}: missing key(s) {missing}; every drug needs short, name, shape, size_mm, mass_kg"
        )
    shape = entry["shape"]
    if shape not in SHAPES:
        raise ConfigError(f"{where}.shape: {shape!r} is not one of {SHAPES}")
    size = tuple(float(v) for v in entry["size_mm"])
    if len(size) != (3 if shape == "box" else 2) or not all(math.isfinite(v) and v > 0 for v in size):
        raise ConfigError(
            f"{where}.size_mm: {list(size)} must be 3 positive numbers for a box, 2 (diameter, height) for a cylinder"
        )
    narrow = sorted(size)[1] if shape == "box" else size[0]
    if narrow >= GRIPPER_STROKE_MM:
        raise ConfigError(
            f"{where}.size_mm: narrower graspable side {narrow} mm does not fit the 85 mm stroke"
        )
    if not (math.isfinite(float(entry["mass_kg"])) and float(entry["mass_kg"]) > 0):
        raise ConfigError(f"{where}.mass_kg must be a finite number > 0")
    colours = {
        k: tuple(int(c) for c in entry[k])
        for k in ("body", "accent", "text", "cap")
        if entry.get(k) is not None
    }
    return DrugSpec(
        short=str(entry["short"]),
        name=str(entry["name"]),
        shape=shape,
        size_mm=size,
        mass_kg=float(entry["mass_kg"]),
        friction=tuple(float(v) for v in entry.get("friction", (0.5, 0.005, 0.001))),
        extra={k: v for k, v in entry.items() if k not in known},
        **colours,
    )


def load_catalog(path: str | Path | None = None) -> list[DrugSpec]:
    """Read the catalog YAML (``conf/sim/catalog.yaml`` by default) into DrugSpecs, in class-id order."""
    path = Path(path) if path is not None else DEFAULT_CATALOG
    if not path.is_file():
        raise ConfigError(f"sim.catalog: catalog file {path} not found; point sim.catalog at a catalog.yaml")
    try:
        with open(path, encoding="utf-8") as fh:
            doc = yaml.safe_load(fh) or {}
    except (yaml.YAMLError, RecursionError, UnicodeDecodeError, OSError) as err:
        first = str(err).strip().splitlines()[0][:160] if str(err).strip() else type(err).__name__
        raise ConfigError(f"{path}: not a readable catalog YAML ({type(err).__name__}: {first})") from None
    entries = doc.get("drugs") if isinstance(doc, dict) else None
    if not entries or not isinstance(entries, list):
        raise ConfigError(f"{path}: expected a top-level 'drugs:' list of drug classes")
    specs = []
    for i, e in enumerate(entries):
        where = f"{path}: drugs[{i}]"
        if not isinstance(e, dict):
            raise ConfigError(f"{where}: each drug must be a mapping (short, name, shape, size_mm, mass_kg, ...)")
        try:
            specs.append(_parse(e, where))
        except (TypeError, ValueError, OverflowError) as err:
            if isinstance(err, ConfigError):
                raise
            raise ConfigError(f"{where}: a value has the wrong type ({err}); sizes, mass and colours are numbers") from None
    shorts = [s.short for s in specs]
    if len(set(shorts)) != len(shorts):
        raise ConfigError(f"{path}: duplicate short names in {shorts}")
    return specs


def save_catalog(specs: list[DrugSpec], path: str | Path) -> None:
    """Write the catalog used for a data set (written beside its splits)."""
    with open(path, "w") as fh:
        yaml.safe_dump({"drugs": [s.to_dict() for s in specs]}, fh, sort_keys=False)


CLASS_NAMES: tuple[str, ...] = tuple(s.short for s in load_catalog())
