"""Result documents: what a study returns and what ``--format json`` prints.

Every document has ``scenario``, ``status`` (``optimal``, ``feasible``, ``infeasible``,
``error``) and ``summary``; study kinds add ``schedule`` (per-orbit arrays), ``design``
and ``budgets`` (sizing) or ``nodes`` (collocation). Quantities carry their unit in the key.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

STATUSES = ("optimal", "feasible", "infeasible", "error")


DISPLAY_UNITS = {"J": ("W h", 1.0 / 3600.0)}
"""Units a binding's text shows instead of its SI ``unit`` (``to_json`` keeps SI)."""


@dataclass(frozen=True)
class Binding:
    """A constraint that limits (or breaks) a design.

    Attributes:
        constraint: its name (``volume``, ``mass``, ``energy balance (Eq. 8)``, ...).
        used, limit: the amount needed and the amount allowed, in ``unit``.
        where: when or where it binds (``orbit 412``), if it varies.
    """

    constraint: str
    used: float
    limit: float
    unit: str
    where: str = ""

    @property
    def excess(self) -> float:
        return self.used - self.limit

    def describe(self) -> str:
        """One line for a reader: energies in W h (a battery is rated so), the rest in ``unit``."""
        verb = "exceeds" if self.excess > 0 else "is within"
        unit, scale = DISPLAY_UNITS.get(self.unit, (self.unit, 1.0))
        used, limit = self.used * scale, self.limit * scale
        text = f"{self.constraint}: {used:.4g} {unit} {verb} {limit:.4g} {unit}"
        if self.where:
            text += f" ({self.where})"
        return text

    def to_json(self) -> dict:
        return {
            "constraint": self.constraint,
            "used": self.used,
            "limit": self.limit,
            "unit": self.unit,
            "excess": self.excess,
            "where": self.where,
        }


@dataclass
class StudyResult:
    """The outcome of one scenario."""

    scenario: str
    kind: str
    status: str
    summary: dict[str, Any] = field(default_factory=dict)
    schedule: dict[str, list] | None = None
    sections: dict[str, Any] = field(default_factory=dict)
    """Kind-specific documents: ``design``, ``budgets``, ``nodes``, ``solver``."""
    binding: list[Binding] = field(default_factory=list)
    message: str = ""
    wall_s: float = 0.0
    artifacts: dict[str, Any] = field(default_factory=dict)
    """Data for figures and tables that is not part of the JSON document."""
    key: str = ""
    """Its key in the study cache (:mod:`sizing.cache`), when it went through one."""
    origin: str = "solved"
    """``solved`` in this run, or ``cached`` (taken from the study cache)."""

    def __post_init__(self):
        if self.status not in STATUSES:
            raise ValueError(f"status {self.status!r} not in {STATUSES}")

    def to_json(self) -> dict[str, Any]:
        doc: dict[str, Any] = {"scenario": self.scenario, "status": self.status}
        doc.update({k: v for k, v in self.sections.items() if k in ("design", "budgets")})
        doc["summary"] = self.summary
        if self.schedule is not None:
            doc["schedule"] = self.schedule
        doc.update({k: v for k, v in self.sections.items() if k not in ("design", "budgets")})
        if self.binding:
            doc["binding"] = [b.to_json() for b in self.binding]
        if self.message:
            doc["message"] = self.message
        return jsonable(doc)


def budget_entry(used: float, limit: float, cbe: float | None = None) -> dict[str, float]:
    """One line of a budget (mass, volume, power, energy): used, limit and the margin left.

    With ``cbe`` ``used`` is the maximum expected value, and the entry also
    holds the current best estimate and the growth allowance between the two."""
    out = {"used": float(used), "limit": float(limit), "margin": float(limit - used)}
    if cbe is not None:
        out.update(cbe=float(cbe), allowance=float(used - cbe))
    return out


def jsonable(obj: Any) -> Any:
    """Plain JSON types: numpy to Python, non-finite floats to None."""
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return [jsonable(v) for v in obj.tolist()]
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        x = float(obj)
        return x if math.isfinite(x) else None
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj
