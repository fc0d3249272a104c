"""Verified lunar transfers kept as the start of the next solve of the same problem.

A solve from the built-in guess (:mod:`sizing.studies.lunar`) takes hours for a verified
transfer (the benchmark's figure is in ``bench/results.json``). A verified transfer can be
kept in the catalog folder's ``transfers/`` (``sizing solve NAME --store-transfer``) as
two solutions: the mesh that met the rule (``parent``) and its every-segment split
(``fine``), with the problem they solve (:class:`formulations.lunar_transfer.TransferConfig`
as numbers) and the record of the run that made them.

A later solve of the same problem starts from them and takes nothing else on trust: it
solves the parent mesh again from its point, then the split from the stored split (so the
change of m_f/m_0 between the two is measured again), and verifies the result with DOP853
segment by segment like any other (:func:`sizing.studies.lunar.solve`). A different problem
(another mass, thrust, Isp, target radius, time bounds) starts from the nearest stored
transfer (:func:`nearest`) and walks to its own (:mod:`sizing.studies.lunar.fast`); only a
problem with none within reach is solved from the guess.

A solve that is stopped before it is verified can keep its **progress** in
``transfers/partial/`` (``--store-transfer`` writes it after every mesh pass): the last
pass's solution, the first mesh's optimum, the passes so far and how the solve began. The
checkpoints of :mod:`sizing.transfer_checkpoint` do that within one machine and one version
of the code; this file goes with the catalog, so a one-to-two-hour solve goes on where it
stopped on another machine or with later code. It is a start, never a result: the solve
goes on with the next mesh pass (from the kept multipliers: of a pass that stopped short,
when the next pass converges on its mesh; of a converged pass, carried onto a small
refinement of it; else from the primal point) and verifies like any other, and a verified
transfer stored for the problem removes it. A split that stopped short is kept with it
(its iterate and multipliers), and the next solve goes on with the split.

A **continuation in mass** (``continue_from``) keeps its progress too, after every converged
mass step on the first mesh: the step's mass and solution, the next step's length, the
steps so far and IPOPT's multipliers at that step (a mass step starts from them: from the
primal point alone the 3 kg source took 2856 iterations to converge again, a step 86-386).
The solve goes on with the next mass step.

A transfer into an inclined lunar orbit plane (:mod:`formulations.lunar_spatial`) is kept the
same way in ``transfers/spatial/``, its solutions with ``z``, ``vz`` and ``beta`` besides;
a planar problem never reads one.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from formulations import lunar_spatial as ls
from formulations import lunar_transfer as lt
from sizing.errors import InputError, InputIssue
from sizing.solvers import Multipliers

FOLDER = "transfers"
"""Folder of the stored transfers, inside the catalog folder."""

FORMAT = 1
"""Version of the file layout; a file of another version is an input error."""

SOLUTION_KEYS = ("pi", "x", "y", "vx", "vy", "mr", "t", "th", "S", "phi0", "phase", "ell")
"""Arrays of a solution dict (:func:`formulations.lunar_transfer.solution`)."""

SPATIAL_KEYS = ("z", "vz", "beta")
"""The further arrays of a spatial transfer's solution (:mod:`formulations.lunar_spatial`)."""

SPATIAL = "spatial"
"""Subfolder of :data:`FOLDER` with the transfers into an inclined lunar orbit plane."""


def _keys(sol) -> tuple[str, ...]:
    return SOLUTION_KEYS + (SPATIAL_KEYS if "z" in sol else ())


MESHES = ("parent", "fine")

PARTIAL = "partial"
"""Subfolder of :data:`FOLDER` with the progress of stopped solves (module docstring)."""

MULTIPLIER_KINDS = ("constraints", "lower", "upper")
"""The fields of :class:`sizing.solvers.Multipliers`, each kept as names and values."""

MULTIPLIER_SETS = ("multipliers", "split.multipliers")
"""Prefixes of the multiplier sets a file may keep: the last pass's (or mass step's), and
those of a stopped every-segment split."""


@dataclass(frozen=True)
class Progress:
    """A stopped solve's progress as stored: ``sol`` (the last mesh pass's solution, not
    verified, or the last mass step's), ``coarse`` (the first mesh's optimum, if that pass
    converged), ``laid`` (the start the solve was laid from), ``multipliers`` (a mass
    step's or the last mesh pass's) and ``record`` (``passes`` so far, or
    ``mass``: ``m_from_kg``, ``m_kg``, ``step_kg``, ``steps``; ``began``: how the solve
    began, ``scenario``, ``date``). When the every-segment split of ``sol`` (a mesh within
    the rule, solved to optimality) stopped short, ``split`` is its last iterate and
    ``split_multipliers`` its multipliers: the next solve goes on with the split."""

    path: Path
    problem: dict
    sol: dict
    record: dict
    coarse: dict | None = None
    laid: dict | None = None
    multipliers: Multipliers | None = None
    split: dict | None = None
    split_multipliers: Multipliers | None = None

    @property
    def stage(self) -> str:
        """``mass`` (a continuation's mass step) or ``pass`` (a mesh pass)."""
        return "mass" if "mass" in self.record else "pass"

    def describe(self) -> str:
        n = lt.mesh_of(self.sol).n_segments
        if self.stage == "mass":
            m = self.record["mass"]
            where = f"mass step at {m['m_kg']:.4g} kg on the way from {m['m_from_kg']:g} kg"
        elif self.split is not None:
            n = lt.mesh_of(self.split).n_segments
            where = f"every-segment split, stopped at pass {self.record['passes'][-1]['pass']}"
        else:
            where = f"mesh pass {self.record['passes'][-1]['pass']}"
        made = self.record.get("date", "?")
        return f"the stored progress {PARTIAL}/{self.path.name} ({where}, {n} segments, made {made})"


@dataclass(frozen=True)
class StoredTransfer:
    """A verified transfer as stored: ``parent`` (the mesh that met the rule) and ``fine``
    (its every-segment split) as solution dicts, the ``problem`` they solve, ``record``
    (how they were made: passes, iterations, times, verification figures) and, if kept,
    ``coarse``: the first mesh's optimum, where a continuation in mass from it starts."""

    path: Path
    problem: dict
    parent: dict
    fine: dict
    record: dict
    coarse: dict | None = None


def problem_of(cfg: lt.TransferConfig) -> dict:
    """The problem a transfer solves, as JSON numbers."""
    return json.loads(json.dumps(dataclasses.asdict(cfg)))


def same_problem(a: dict, b: dict) -> bool:
    """Equal keys and values (floats to 1e-12 relative: the same numbers written twice)."""
    if a.keys() != b.keys():
        return False

    def eq(u, v):
        if isinstance(u, list) and isinstance(v, list):
            return len(u) == len(v) and all(eq(p, q) for p, q in zip(u, v))
        if isinstance(u, (int, float)) and isinstance(v, (int, float)):
            return math.isclose(u, v, rel_tol=1e-12, abs_tol=0.0)
        return u == v

    return all(eq(a[k], b[k]) for k in a)


def folder(root: str | Path) -> Path:
    return Path(root) / FOLDER


def config_of(problem: dict) -> lt.TransferConfig:
    """A stored problem as a config: a spatial one's when it names a target plane."""
    cls = ls.SpatialTransferConfig if "inclination_rad" in problem else lt.TransferConfig
    return cls(**{**problem, "tf_days": tuple(problem["tf_days"])})


def _folder_of(root: str | Path, cfg: lt.TransferConfig) -> Path:
    return folder(root) / SPATIAL if ls.is_spatial(cfg) else folder(root)


def save(
    path: str | Path, cfg: lt.TransferConfig, parent: dict, fine: dict, record: dict, coarse: dict | None = None
) -> Path:
    """Write a verified transfer (``.npz``); ``fine``'s mesh must be ``parent``'s split in two."""
    pm, fm = lt.mesh_of(parent), lt.mesh_of(fine)
    if not pm.split(np.full(pm.n_segments, 2)).same_as(fm):
        raise ValueError("the fine solution's mesh is not the parent's every-segment split")
    sols = {"parent": parent, "fine": fine, **({"coarse": coarse} if coarse is not None else {})}
    return _write(path, cfg, sols, record)


def _write(path: str | Path, cfg: lt.TransferConfig, sols: dict, record: dict, multipliers: dict | None = None) -> Path:
    """``multipliers``: sets of :class:`sizing.solvers.Multipliers` by the prefix they are
    kept under (:data:`MULTIPLIER_SETS`), None ones left out."""
    arrays = {f"{m}.{k}": np.asarray(sol[k]) for m, sol in sols.items() for k in _keys(sol)}
    for prefix, mult in (multipliers or {}).items():
        if mult is None:
            continue
        for kind in MULTIPLIER_KINDS:
            named = getattr(mult, kind)
            arrays[f"{prefix}.{kind}.name"] = np.array(list(named), dtype=str)
            arrays[f"{prefix}.{kind}.value"] = np.array(list(named.values()), dtype=float)
    meta = {"format": FORMAT, "problem": problem_of(cfg), "record": record}
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".part")
    with open(tmp, "wb") as fh:
        np.savez_compressed(fh, meta=np.array(json.dumps(meta, default=float)), **arrays)
    tmp.replace(path)  # a stopped save leaves the old file
    return path


def _not_a(path: Path, what: str, why: str) -> InputError:
    """The input error of a file that is not ``what`` this version wrote, naming the file."""
    return InputError([InputIssue(str(path), None, None, f"expected {what}: {why}")])


def _read(path: Path, what: str, required: tuple[str, ...], optional: tuple[str, ...]) -> tuple[dict, dict]:
    """The ``meta`` and the solutions of a file :func:`_write` wrote, each checked for shape,
    and each set of its multipliers under its prefix (``sols["multipliers"]``,
    ``sols["split.multipliers"]``; None when it has none)."""

    def bad(why: str) -> InputError:
        return _not_a(path, what, why)

    try:
        with np.load(path, allow_pickle=False) as z:
            meta = json.loads(str(z["meta"]))
            if meta.get("format") != FORMAT:
                raise bad(f"format {meta.get('format')!r}, this version reads {FORMAT}")
            kept = required + tuple(m for m in optional if f"{m}.x" in z.files)
            sols = {m: {k: z[f"{m}.{k}"] for k in _keys({"z"} if f"{m}.z" in z.files else ())} for m in kept}
            mult = {
                prefix: Multipliers(
                    *(
                        dict(zip(z[f"{prefix}.{k}.name"].tolist(), z[f"{prefix}.{k}.value"].tolist()))
                        for k in MULTIPLIER_KINDS
                    )
                )
                if f"{prefix}.constraints.name" in z.files
                else None
                for prefix in MULTIPLIER_SETS
            }
    except InputError:
        raise
    except (OSError, ValueError, KeyError, zipfile.BadZipFile, json.JSONDecodeError) as exc:
        raise bad(f"{type(exc).__name__}: {exc}") from None
    for m, sol in sols.items():
        sol["phi0"] = float(sol["phi0"])
        sol["phase"] = sol["phase"].astype(int)
        try:
            mesh = lt.mesh_of(sol)
        except ValueError as exc:
            raise bad(f"{m} mesh: {exc}") from None
        n = mesh.n_segments
        for k in (*SOLUTION_KEYS[:8], *(SPATIAL_KEYS if "z" in sol else ())):
            if sol[k].shape != (2 * n + 1,):
                raise bad(f"{m}.{k} has shape {sol[k].shape}, expected ({2 * n + 1},) for {n} segments")
    return meta, {**sols, **mult}


def load(path: str | Path) -> StoredTransfer:
    """Read a stored transfer.

    Raises:
        InputError: the file is not one this version wrote (naming the file and what is wrong).
    """
    path = Path(path)
    meta, sols = _read(path, "a stored lunar transfer", MESHES, ("coarse",))
    pm = lt.mesh_of(sols["parent"])
    if not pm.split(np.full(pm.n_segments, 2)).same_as(lt.mesh_of(sols["fine"])):
        raise _not_a(path, "a stored lunar transfer", "the fine mesh is not the parent's every-segment split")
    return StoredTransfer(
        path, meta["problem"], sols["parent"], sols["fine"], meta.get("record", {}), sols.get("coarse")
    )


def _problem_in(path: Path, what: str) -> dict:
    """The problem a file :func:`_write` wrote solves, read without its arrays (a stored
    transfer is megabytes; finding one reads only the problems)."""
    try:
        with np.load(path, allow_pickle=False) as z:
            meta = json.loads(str(z["meta"]))
    except (OSError, ValueError, KeyError, zipfile.BadZipFile, json.JSONDecodeError) as exc:
        raise _not_a(path, what, f"{type(exc).__name__}: {exc}") from None
    if meta.get("format") != FORMAT or not isinstance(meta.get("problem"), dict):
        raise _not_a(path, what, f"format {meta.get('format')!r} with a problem, this version reads {FORMAT}")
    return meta["problem"]


def _find_in(paths, cfg: lt.TransferConfig, what: str) -> Path | None:
    want = problem_of(cfg)
    return next((p for p in sorted(paths) if same_problem(_problem_in(p, what), want)), None)


def find(root: str | Path, cfg: lt.TransferConfig) -> StoredTransfer | None:
    """The stored transfer of ``cfg``'s problem in ``root``'s :data:`FOLDER`, if there is one."""
    path = _find_in(_folder_of(root, cfg).glob("*.npz"), cfg, "a stored lunar transfer")
    return load(path) if path is not None else None


NEIGHBOUR_INPUTS = ("m0_kg", "tmax_N", "isp_s", "r_target_m", "band_m")
"""Inputs in which a stored transfer may differ from the problem it starts (a continuation
walks them, :mod:`sizing.studies.lunar.fast`); with ``tf_days`` the others must be equal."""

NEIGHBOUR_REACH = 1.0
"""Largest distance (:func:`neighbour_distance`) at which a stored transfer is a start:
e^1, a factor 2.7 in mass, thrust, Isp or radius."""


def neighbour_distance(stored: dict, want: dict) -> float | None:
    """How far the problem ``want`` lies from a stored one (both as :func:`problem_of` gives
    them): the sum of ``|ln(want / stored)|`` over :data:`NEIGHBOUR_INPUTS` and the two time
    bounds; None when another input differs (the clock, the GEO radius, the impulse bound,
    the phase spheres), which no walk changes."""
    if stored.keys() != want.keys():
        return None
    rest = [k for k in want if k not in NEIGHBOUR_INPUTS and k != "tf_days"]
    if not same_problem({k: stored[k] for k in rest}, {k: want[k] for k in rest}):
        return None
    pairs = [(stored[k], want[k]) for k in NEIGHBOUR_INPUTS] + list(zip(stored["tf_days"], want["tf_days"]))
    if any(not (a > 0 and b > 0) for a, b in pairs):
        return None
    return float(sum(abs(math.log(b / a)) for a, b in pairs))


@dataclass(frozen=True)
class Neighbour:
    """The stored transfer nearest a problem: its file, the problem it solves, the distance
    and the inputs that differ (``name: (stored, wanted)``)."""

    path: Path
    problem: dict
    distance: float
    changed: dict

    def config(self) -> lt.TransferConfig:
        """The stored problem as a config."""
        return config_of(self.problem)

    def describe(self) -> str:
        if not self.changed:
            return f"the stored transfer of its own problem, {self.path.name}"
        what = ", ".join(f"{k} {a:g} -> {b:g}" for k, (a, b) in self.changed.items() if k != "tf_days")
        if "tf_days" in self.changed:
            (a0, a1), (b0, b1) = self.changed["tf_days"]
            what = ", ".join(x for x in (what, f"time bounds {a0:g}-{a1:g} d -> {b0:g}-{b1:g} d") if x)
        return f"the nearest stored transfer {self.path.name} ({what})"


def nearest(root: str | Path, cfg: lt.TransferConfig) -> Neighbour | None:
    """The stored transfer whose problem is nearest ``cfg``'s (:func:`neighbour_distance`,
    within :data:`NEIGHBOUR_REACH`; the first by file name of equally near ones), when
    none solves ``cfg``'s own problem; read from the problems alone."""
    want = problem_of(cfg)
    best = None
    for path in sorted(_folder_of(root, cfg).glob("*.npz")):  # a spatial one: into the same plane
        problem = _problem_in(path, "a stored lunar transfer")
        d = neighbour_distance(problem, want)
        if d is None or d > NEIGHBOUR_REACH:
            continue
        if d == 0.0 or same_problem(problem, want):
            return None  # its own problem is stored: find() takes it
        if best is None or d < best.distance:
            changed = {k: (problem[k], want[k]) for k in want if not same_problem({k: problem[k]}, {k: want[k]})}
            best = Neighbour(path, problem, d, changed)
    return best


def stored_path(root: str | Path, cfg: lt.TransferConfig) -> Path | None:
    """The file :func:`find` would read for ``cfg``'s problem (read from the problems alone)."""
    return _find_in(_folder_of(root, cfg).glob("*.npz"), cfg, "a stored lunar transfer")


def has_stored(root: str | Path, cfg: lt.TransferConfig) -> bool:
    """Whether :func:`find` would find a stored transfer of ``cfg``'s problem."""
    return stored_path(root, cfg) is not None


def partial_path(root: str | Path, scenario: str) -> Path:
    return folder(root) / PARTIAL / f"{scenario}.npz"


def save_progress(
    root: str | Path,
    scenario: str,
    cfg: lt.TransferConfig,
    sol: dict,
    record: dict,
    coarse: dict | None = None,
    laid: dict | None = None,
    multipliers: Multipliers | None = None,
    split: dict | None = None,
    split_multipliers: Multipliers | None = None,
) -> Path:
    """Keep a stopped solve's progress (:class:`Progress`) as ``transfers/partial/SCENARIO.npz``."""
    _check_progress_record(record, multipliers, ValueError)
    if split is not None:
        m = lt.mesh_of(sol)
        if not m.split(np.full(m.n_segments, 2)).same_as(lt.mesh_of(split)):
            raise ValueError("the split's mesh is not the solution's every-segment split")
    named = (("coarse", coarse), ("laid", laid), ("split", split))
    sols = {"sol": sol, **{m: v for m, v in named if v is not None}}
    mult = {"multipliers": multipliers, "split.multipliers": split_multipliers}
    return _write(partial_path(root, scenario), cfg, sols, {"scenario": scenario, **record}, mult)


MASS_KEYS = ("m_from_kg", "m_kg", "step_kg", "steps")


def _check_progress_record(record: dict, multipliers: Multipliers | None, error) -> None:
    """Progress is kept after a mesh pass (``passes``) or a mass step (``mass``, with the
    step's multipliers); ``error(why)`` is raised otherwise."""
    if "mass" in record:
        missing = [k for k in MASS_KEYS if k not in record["mass"]]
        if missing or multipliers is None:
            raise error(f"a mass step's progress needs {', '.join(missing) or 'its multipliers'}")
    elif not record.get("passes"):
        raise error("progress is kept after a mesh pass or a mass step: the record has no passes and no mass step")
    if "began" not in record:
        raise error("the record does not say how the solve began")


def load_progress(path: str | Path) -> Progress:
    """Read a stopped solve's progress.

    Raises:
        InputError: the file is not one this version wrote (naming the file and what is wrong).
    """
    path = Path(path)
    meta, sols = _read(path, "a lunar solve's stored progress", ("sol",), ("coarse", "laid", "split"))
    record = meta.get("record", {})

    _check_progress_record(
        record, sols["multipliers"], lambda why: _not_a(path, "a lunar solve's stored progress", why)
    )
    return Progress(
        path,
        meta["problem"],
        sols["sol"],
        record,
        sols.get("coarse"),
        sols.get("laid"),
        sols["multipliers"],
        sols.get("split"),
        sols["split.multipliers"],
    )


def find_progress(root: str | Path, cfg: lt.TransferConfig) -> Progress | None:
    """The stored progress of a solve of ``cfg``'s problem, if there is one."""
    path = _find_in((folder(root) / PARTIAL).glob("*.npz"), cfg, "a lunar solve's stored progress")
    return load_progress(path) if path is not None else None


def folder_digest(root: str | Path) -> str:
    """Hash of the stored transfers and progress (names and bytes): a study's cache key includes it."""
    h = hashlib.sha256()
    base = folder(root)
    for p in [p for sub in ("", PARTIAL, SPATIAL) for p in sorted((base / sub).glob("*.npz"))]:
        h.update(str(p.relative_to(base)).encode() + b"\0" + p.read_bytes() + b"\0")
    return h.hexdigest()
