"""Checkpoints of a lunar-transfer solve, so that a stopped solve resumes where it was.

A transfer that is not stored (:mod:`sizing.transfer_store`) takes one to two hours of IPOPT
here: a continuation in mass on the first mesh, then four or five mesh passes. A solve
that is stopped (a killed process, a machine taken back, the end of a working session)
would otherwise start again from nothing. So :func:`sizing.studies.lunar.solve` keeps the
state after each converged mass step and after each mesh pass in one file, and the next
solve of the same study, with the same code, starts from the latest one:

* after a mass step (or the first re-solve of the source's optimum): the step's mass,
  solution, multipliers, the next step's length and the steps so far
  (:func:`sizing.studies.lunar.continue_in_mass` goes on from there);
* after a mesh pass: the passes so far, the pass's solution and multipliers and the first
  mesh's optimum (:func:`sizing.studies.lunar.refine` goes on from there).
* after a piece of the every-segment split that stopped short: the same, with the split's
  iterate and multipliers (the next piece goes on from them).

That state is exactly what the uninterrupted solve hands from one step to the next, so a
resumed solve ends on the same transfer; the result says which stage it resumed from. The
file is removed once the study has a result that is not an error.

A checkpoint belongs to one **key**: the scenario as validated and the scenarios it
starts from, the transfer problem (:class:`formulations.lunar_transfer.TransferConfig`),
the stored transfers, the IPOPT executable and a hash of the code that computes a transfer
(:data:`SOURCES`). Any change there finds no checkpoint (the old one is left, and named
by its key). The folder is ``$SIZING_CHECKPOINTS``, or ``$XDG_CACHE_HOME/sizing/checkpoints``
(``~/.cache/sizing/checkpoints``); ``SIZING_CHECKPOINTS=off`` keeps none.
"""

from __future__ import annotations

import ast
import datetime
import hashlib
import os
import pickle
from dataclasses import dataclass
from pathlib import Path

PACKAGE_ROOT = Path(__file__).resolve().parents[1]

SOURCES = (
    "formulations/lunar_transfer.py",
    "formulations/lunar_mesh.py",
    "formulations/lunar_guess.py",
    "formulations/lunar_verify.py",
    "formulations/core/pbrfbp.py",
    "formulations/core/propagate.py",
    "formulations/core/constants.py",
    "formulations/lunar_casadi.py",
    "formulations/lunar_switching.py",
    "sizing/studies/lunar/__init__.py",
    "sizing/studies/lunar/policy.py",
    "sizing/studies/lunar/start.py",
    "sizing/studies/lunar/collocation.py",
    "sizing/studies/lunar/refinement.py",
    "sizing/studies/lunar/fast.py",
    "sizing/studies/lunar/mass.py",
    "sizing/studies/lunar/persist.py",
    "sizing/studies/lunar/summary.py",
    "sizing/studies/lunar/study.py",
    "sizing/ipopt_inprocess.py",
    "sizing/solvers.py",
    "sizing/transfer_store.py",
    "sizing/transfer_checkpoint.py",
)
"""The code whose edit can change what a transfer solve does next from a checkpoint."""

FORMAT = 1
"""Version of the checkpoint's contents; another version is not read."""


def folder() -> Path | None:
    """Where checkpoints are kept (module docstring); None when they are switched off."""
    env = os.environ.get("SIZING_CHECKPOINTS", "").strip()
    if env.lower() == "off":
        return None
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "sizing" / "checkpoints"


def source_hash(root: Path = PACKAGE_ROOT) -> str:
    """Hash of :data:`SOURCES` as code: their syntax trees without docstrings (nor the strings
    that document a constant), so that an edit of a comment, a docstring or the layout keeps
    the checkpoints."""
    h = hashlib.sha256()
    for rel in SOURCES:
        p = root / rel
        tree = ast.parse(p.read_text()) if p.exists() else ast.Module(body=[], type_ignores=[])
        for node in ast.walk(tree):
            body = getattr(node, "body", None)
            if isinstance(body, list):
                node.body = [b for b in body if not _is_docstring(b)] or [ast.Pass()]
        h.update(rel.encode() + b"\0" + ast.dump(tree).encode() + b"\0")
    return h.hexdigest()


def _is_docstring(node) -> bool:
    return isinstance(node, ast.Expr) and isinstance(node.value, ast.Constant) and isinstance(node.value.value, str)


@dataclass(frozen=True)
class Checkpoint:
    """The checkpoint file of one study key (:func:`for_study`)."""

    path: Path
    key: str

    def load(self) -> dict | None:
        """The latest saved state (a dict with ``stage`` ``"mass"`` or ``"pass"``), or None
        when there is none or it cannot be read (a damaged file is a miss, never an error)."""
        try:
            with open(self.path, "rb") as fh:
                state = pickle.load(fh)
        except FileNotFoundError:
            return None
        except Exception:  # a truncated or foreign file: start from the beginning
            return None
        if not isinstance(state, dict) or state.get("format") != FORMAT or state.get("key") != self.key:
            return None
        return state

    def save(self, stage: str, **state) -> None:
        """Keep ``state`` as the latest (written whole, then renamed: a stop mid-write keeps the last)."""
        self.path.parent.mkdir(parents=True, exist_ok=True)
        doc = {
            "format": FORMAT,
            "key": self.key,
            "stage": stage,
            "saved": datetime.datetime.now().isoformat(timespec="seconds"),
            **state,
        }
        tmp = self.path.with_name(f"{self.path.name}.{os.getpid()}.part")
        with open(tmp, "wb") as fh:
            pickle.dump(doc, fh, protocol=pickle.HIGHEST_PROTOCOL)
        tmp.replace(self.path)

    def remove(self) -> None:
        self.path.unlink(missing_ok=True)


def for_study(name: str, key_parts: dict) -> Checkpoint | None:
    """The checkpoint of study ``name`` with these inputs (``key_parts``: JSON-able, see the
    module docstring), or None when checkpoints are switched off."""
    from sizing.cache import digest

    where = folder()
    if where is None:
        return None
    key = digest({**key_parts, "source": source_hash()})
    return Checkpoint(where / f"{name}-{key[:16]}.pkl", key)


def describe(state: dict) -> str:
    """One line on where a resumed solve starts, for its progress and its record."""
    if state["stage"] == "mass":
        if state["m_kg"] == state.get("m_from_kg"):
            return f"the source's optimum at {state['m_kg']:.4g} kg solved again, saved {state['saved']}"
        return f"a mass step at {state['m_kg']:.4g} kg saved {state['saved']}"
    last = state["passes"][-1]
    where = "the every-segment split, stopped at pass" if state.get("split") is not None else "mesh pass"
    return f"{where} {last['pass']} ({last['segments']} segments) saved {state['saved']}"
