"""Prescription orders: ``order="Amo:2,Ban:1"`` asks for two Amoxicillin and one Band-Aid; the loop picks only
the requested classes and counts, and reports what it could not fill."""

from __future__ import annotations

from dataclasses import dataclass, field

from datasets.errors import ConfigError


@dataclass
class Order:
    requested: dict[str, int]
    filled: dict[str, int] = field(default_factory=dict)

    @classmethod
    def parse(cls, text: str | None, classes) -> Order | None:
        """``"Amo:2,Ban:1"`` -> Order; None/"" -> None (clear the whole tray). Unknown classes are an error."""
        if text is None or not str(text).strip():
            return None
        known = list(classes)
        req: dict[str, int] = {}
        for part in str(text).split(","):
            name, _, count = part.strip().partition(":")
            name = name.strip()
            if name not in known:
                raise ConfigError(f"order: unknown drug class {name!r} in {text!r}; known: {known}")
            try:
                n = int(count) if count.strip() else 1
            except ValueError as err:
                raise ConfigError(f"order: count {count!r} of {name} in {text!r} is not an integer") from err
            if n <= 0:
                raise ConfigError(f"order: count of {name} must be >= 1, got {n}")
            req[name] = req.get(name, 0) + n
        return cls(req, {k: 0 for k in req})

    def wants(self, class_name: str) -> bool:
        return self.filled.get(class_name, 0) < self.requested.get(class_name, 0)

    def add(self, class_name: str) -> None:
        self.filled[class_name] = self.filled.get(class_name, 0) + 1

    @property
    def done(self) -> bool:
        return all(self.filled.get(k, 0) >= n for k, n in self.requested.items())

    def unfilled(self) -> dict[str, int]:
        return {k: n - self.filled.get(k, 0) for k, n in self.requested.items() if self.filled.get(k, 0) < n}

    def describe(self) -> str:
        parts = [f"{k} {self.filled.get(k, 0)}/{n}" for k, n in self.requested.items()]
        miss = self.unfilled()
        tail = (
            "filled" if not miss else "NOT filled: " + ", ".join(f"{k} short by {n}" for k, n in miss.items())
        )
        return f"order {', '.join(parts)} -- {tail}"
