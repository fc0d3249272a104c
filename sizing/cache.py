"""Cache of solved studies, keyed by everything a result depends on.

A study's key has two parts:

* the **static part**, known before solving: the scenario as validated (its dataclass,
  not its file: a comment or a reordering is no change), what the study is (a scenario,
  or one case of the battery trade), the keys of the studies it starts from, a hash of the
  suite's own source that can change a result (:data:`SOURCE_DIRS`), and the solvers'
  versions (:func:`solver_fingerprint`);
* the **catalog part**, found by solving: the catalog rows and columns the study actually
  read, recorded by a :class:`Trace` (a catalog whose tables note every access), with the
  values they had.

The cache keeps, for each static part, the list of catalog addresses its last solve read
(``trace``) and, for each static part with those addresses' values, the result
(``result``). A lookup reads the current values at the recorded addresses: an edit to a row
no study read changes no key, an edit to a value one did read misses that study and, by
its key, every study that starts from it.

Storage is :mod:`diskcache` (SQLite and files, safe across processes; writes are atomic).
An entry that cannot be read back (a truncated file, an unpickling error) is a miss and is
removed. ``explain`` compares the current inputs with those of the last solve of the
scenario (``last``) and says why it would be solved again.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from sizing.catalog import KEYED_TABLES, Catalog

PACKAGE_ROOT = Path(__file__).resolve().parents[1]
SOURCE_DIRS = ("formulations", "sizing")
"""Source folders whose code can change a result."""
SOURCE_EXCLUDE = ("sizing/report/", "sizing/cli.py", "sizing/doctor.py", "sizing/cache.py")
"""Code that only presents results or runs the command (an edit there keeps the cache)."""

TABLES = KEYED_TABLES
"""Catalog tables keyed by name; ``components`` is a sequence keyed by (vehicle, name)."""

ALL = "*"
KEYS = "#rows"
EXISTS = "#exists"


# --------------------------------------------------------------------------- tracing


class _Reads:
    """Addresses ``(table, row, column)`` read: a column, ``*`` for the whole row (a method
    of the row was used), or ``(table, None, '#rows')`` for the set of rows."""

    def __init__(self):
        self.seen: set[tuple] = set()

    def add(self, table: str, row, column: str) -> None:
        self.seen.add((table, row, column))


def _plain(key):
    return list(key) if isinstance(key, tuple) else key


@functools.lru_cache(maxsize=None)
def _columns(row_type: type) -> frozenset[str]:
    """A row type's columns, once per type (a traced study reads rows in its inner loops)."""
    return frozenset(f.name for f in dataclasses.fields(row_type))


def _itself(row):
    return row


class _Row:
    """A catalog row that notes which of its columns are read."""

    __slots__ = ("_row", "_table", "_key", "_reads")

    def __init__(self, row, table: str, key, reads: _Reads):
        object.__setattr__(self, "_row", row)
        object.__setattr__(self, "_table", table)
        object.__setattr__(self, "_key", key)
        object.__setattr__(self, "_reads", reads)

    def __getattr__(self, name: str):
        row = object.__getattribute__(self, "_row")
        # a method or property may read any column: count the whole row
        self._reads.add(self._table, self._key, name if name in _columns(type(row)) else ALL)
        return getattr(row, name)

    def __setattr__(self, name, value):
        raise dataclasses.FrozenInstanceError(name)

    def __eq__(self, other):
        self._reads.add(self._table, self._key, ALL)
        return self._row == (other._row if isinstance(other, _Row) else other)

    def __hash__(self):
        return hash(self._row)

    def __repr__(self):
        return f"traced {self._row!r}"

    def __reduce__(self):  # a result that keeps a row keeps the row itself
        return _itself, (self._row,)


class _Table(Mapping):
    """A catalog table that notes the rows read (and, when it is listed, its set of rows)."""

    def __init__(self, table: str, rows: Mapping, reads: _Reads):
        self._name, self._rows, self._reads = table, rows, reads

    def __getitem__(self, key):
        row = self._rows[key]
        if not dataclasses.is_dataclass(row):
            self._reads.add(self._name, key, ALL)
            return row
        return _Row(row, self._name, key, self._reads)

    def __contains__(self, key):
        # whether a row exists is a read of that row
        self._reads.add(self._name, key, EXISTS)
        return key in self._rows

    def __iter__(self):
        self._reads.add(self._name, None, KEYS)
        return iter(self._rows)

    def __len__(self):
        self._reads.add(self._name, None, KEYS)
        return len(self._rows)


class _Components(Sequence):
    """The components table (a sequence keyed by vehicle and name) that notes its reads."""

    def __init__(self, rows: tuple, reads: _Reads):
        self._rows, self._reads = rows, reads

    def _wrap(self, c):
        return _Row(c, "components", (c.vehicle, c.name), self._reads)

    def __getitem__(self, i):
        if isinstance(i, slice):
            return tuple(self._wrap(c) for c in self._rows[i])
        return self._wrap(self._rows[i])

    def __iter__(self):
        self._reads.add("components", None, KEYS)
        return (self._wrap(c) for c in self._rows)

    def __len__(self):
        self._reads.add("components", None, KEYS)
        return len(self._rows)


class Trace:
    """A catalog for one study that records every row and column the study reads.

    ``trace.catalog`` is used in place of the catalog; ``trace.addresses()`` lists what was
    read, in a stable order."""

    def __init__(self, cat: Catalog):
        self._reads = _Reads()
        tables = {t: _Table(t, getattr(cat, t), self._reads) for t in TABLES}
        self.catalog = dataclasses.replace(cat, components=_Components(cat.components, self._reads), **tables)

    def addresses(self) -> list[list]:
        return sorted(([t, _plain(r), c] for t, r, c in self._reads.seen), key=json.dumps)


def value_at(cat: Catalog, address: Sequence) -> str:
    """The text of what ``address`` read in ``cat`` (``<none>`` for a row it does not have)."""
    table, row, column = address
    if table == "components":
        rows = {(c.vehicle, c.name): c for c in cat.components}
    else:
        rows = getattr(cat, table)
    if column == KEYS:
        return repr(sorted(map(repr, rows)))
    key = tuple(row) if isinstance(row, list) else row
    if key not in rows:
        return "<none>"
    r = rows[key]
    if column == EXISTS:
        return "yes"
    if column == ALL:
        return repr(dataclasses.astuple(r)) if dataclasses.is_dataclass(r) else repr(r)
    return repr(getattr(r, column))


def describe(addresses: list) -> list[str]:
    """What a person looks for in the files, a line per row:
    ``thrusters.csv ECRA ONERA: isp_s, mass_kg`` (``whole row`` when a method of the row
    was used, ``exists`` for a membership test, ``its list of rows`` for a listing)."""
    rows: dict[tuple, list[str]] = {}
    for table, row, column in addresses:
        name = (
            "(its list of rows)"
            if column == KEYS
            else (" / ".join(map(str, row)) if isinstance(row, list) else str(row))
        )
        what = {ALL: "whole row", EXISTS: "exists", KEYS: ""}.get(column, column)
        rows.setdefault((table, name), []).append(what)
    return [
        f"{t}.csv {n}" + (f": {', '.join(c for c in cols if c)}" if any(cols) else "") for (t, n), cols in rows.items()
    ]


def _one(address) -> str:
    return describe([address])[0]


# --------------------------------------------------------------------------- keys


def digest(doc: Any) -> str:
    return hashlib.sha256(json.dumps(doc, sort_keys=True, default=str).encode()).hexdigest()


def scenario_document(scn) -> dict:
    """The scenario as validated, without what cannot change a result (its file's path and
    description, whether the default report lists it); a whole number in a float key is
    that float (``10`` and ``10.0`` in a file are one value)."""
    doc = {}
    for f in dataclasses.fields(scn):
        if f.name in ("path", "description", "in_default_report"):
            continue
        value = getattr(scn, f.name)
        if dataclasses.is_dataclass(value):
            value = {g.name: _canonical(g, getattr(value, g.name)) for g in dataclasses.fields(value)}
        doc[f.name] = value
    obj = getattr(scn, "objective", None)
    if getattr(obj, "probability", 0) > 0 and scn.path is not None:
        # a sizing to a probability reads its uncertainty file: its text is an input too
        spreads = Path(scn.path).parent.parent / "uncertainty" / f"{obj.uncertainty}.toml"
        doc["uncertainty_file"] = file_digest(spreads) if spreads.is_file() else None
    return doc


def _canonical(f: dataclasses.Field, value):
    if f.metadata.get("kind") == "float" and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    if f.metadata.get("kind") == "list_float" and isinstance(value, (list, tuple)):
        return [float(v) for v in value]
    return list(value) if isinstance(value, tuple) else value


@functools.lru_cache(maxsize=1)
def source_fingerprint(root: str = str(PACKAGE_ROOT)) -> str:
    """Hash of the suite's source that can change a result (:data:`SOURCE_DIRS`)."""
    h = hashlib.sha256()
    base = Path(root)
    for d in SOURCE_DIRS:
        for p in sorted((base / d).rglob("*.py")):
            rel = p.relative_to(base).as_posix()
            if any(rel.startswith(x) for x in SOURCE_EXCLUDE):
                continue
            h.update(rel.encode() + b"\0" + p.read_bytes() + b"\0")
    return h.hexdigest()


def solver_fingerprint() -> dict[str, str]:
    """Versions of the solvers a result may come from, and a hash of the IPOPT executable."""
    from sizing import solvers

    ip = solvers.ipopt_info()
    return {"ipopt": f"{ip.version} {ip.linear_solver} {file_digest(ip.path)}", "highs": solvers.highs_info().version}


def file_digest(path) -> str:
    """Short hash of a file's bytes (an executable: the same build wherever it is linked from)."""
    return hashlib.sha256(Path(path).resolve().read_bytes()).hexdigest()[:16]


@dataclass(frozen=True)
class Inputs:
    """The static part of a study's key, part by part (``explain`` compares them)."""

    scenario: dict
    task: str
    upstream: dict[str, str]
    source: str
    solvers: dict[str, str]

    def parts(self) -> dict[str, str]:
        return {
            "scenario": digest(self.scenario),
            "task": self.task,
            "upstream": digest(self.upstream),
            "source": self.source,
            "solvers": digest(self.solvers),
        }

    @property
    def key(self) -> str:
        return digest(self.parts())


def full_key(static: str, cat: Catalog, addresses: list) -> str:
    return digest([static, [[a, value_at(cat, a)] for a in addresses]])


# --------------------------------------------------------------------------- storage


@dataclass
class Hit:
    value: Any
    key: str


_MISSING = object()


class StudyCache:
    """The cache folder (see the module docstring). Safe to share between processes."""

    def __init__(self, folder: str | Path):
        import diskcache

        self.folder = Path(folder)
        self._db = diskcache.Cache(str(self.folder), size_limit=2**34, eviction_policy="least-recently-stored")

    def close(self) -> None:
        self._db.close()

    def __getstate__(self):  # a pool task reopens the folder
        return {"folder": self.folder}

    def __setstate__(self, state):
        self.__init__(state["folder"])

    def _get(self, key, attempts: int = 5):
        for k in range(attempts):
            try:
                value = self._db.get(key, default=_MISSING)
            except Exception:  # a truncated or unreadable entry is a miss; drop it
                try:
                    self._db.delete(key)
                except Exception:
                    pass
                return None
            if value is not _MISSING:
                return value
            # diskcache returns the default when a large value's file is replaced by another
            # process between its index read and its file read (two writers of one key): the
            # key is still there, so read again (measured: 1 read in 80 missed in the test of
            # two processes writing the same 40 keys)
            if key not in self._db:
                return None
            time.sleep(0.01 * (k + 1))
        return None

    def lookup(self, inputs: Inputs, cat: Catalog) -> Hit | None:
        static = inputs.key
        addresses = self._get(("trace", static))
        if addresses is None:
            return None
        key = full_key(static, cat, addresses)
        value = self._get(("result", key))
        return None if value is None else Hit(value, key)

    def store(self, inputs: Inputs, cat: Catalog, addresses: list, value: Any, name: str) -> str:
        static = inputs.key
        key = full_key(static, cat, addresses)
        self._db.set(("result", key), value)
        self._db.set(("trace", static), addresses)
        self._db.set(
            ("last", name, inputs.task),
            {
                "parts": inputs.parts(),
                "scenario": inputs.scenario,
                "upstream": inputs.upstream,
                "reads": [[a, value_at(cat, a)] for a in addresses],
            },
        )
        return key

    def last(self, name: str, task: str) -> dict | None:
        return self._get(("last", name, task))

    def memo(self, key: tuple, make):
        """A value computed from cached results only (``key`` names every input, for
        example a study's key), computed once."""
        value = self._get(("memo",) + tuple(key))
        if value is None:
            value = make()
            self._db.set(("memo",) + tuple(key), value)
        return value


def cached_call(
    cache: StudyCache | None,
    inputs: Inputs | None,
    cat: Catalog,
    name: str,
    compute,
    *,
    fresh: bool = False,
    keep=lambda value: True,
    stored=lambda value: value,
) -> tuple[Any, str, str]:
    """``compute(catalog)``, or its cached value: returns ``(value, key, origin)`` with origin
    ``cached`` or ``solved``. Without a cache or ``inputs`` (a study that cannot be keyed)
    it computes. ``fresh`` ignores the cache but refreshes it; ``keep`` says whether a
    value may be stored (failed solves are not), ``stored`` what is stored."""
    if cache is None or inputs is None:
        return compute(cat), "", "solved"
    if not fresh:
        hit = cache.lookup(inputs, cat)
        if hit is not None:
            return hit.value, hit.key, "cached"
    trace = Trace(cat)
    value = compute(trace.catalog)
    key = cache.store(inputs, cat, trace.addresses(), stored(value), name) if keep(value) else ""
    return value, key, "solved"


def explain(cache: StudyCache | None, name: str, inputs: Inputs, cat: Catalog) -> dict:
    """What a study depends on and whether (and why) it would be solved again.

    Returns ``{"status": "cached" | "solve", "reasons": [...], "reads": [...],
    "addresses": [...]}``: the catalog addresses the last solve read, and as lines for a person."""
    last = cache.last(name, inputs.task) if cache is not None else None
    if last is None:
        return {"status": "solve", "reasons": ["never solved with this cache"], "reads": [], "addresses": []}
    reasons = []
    now = inputs.parts()
    for part, label in (
        ("scenario", "the scenario's values changed"),
        ("source", "the suite's source changed"),
        ("solvers", "the solver versions changed"),
        ("task", "the task changed"),
    ):
        if last["parts"][part] != now[part]:
            reasons.append(label + _changed_keys(last["scenario"], inputs.scenario) if part == "scenario" else label)
    if last["parts"]["upstream"] != now["upstream"]:
        for up, k in inputs.upstream.items():
            if last["upstream"].get(up) != k:
                reasons.append(f"{up} (which it starts from) has another result")
    reasons += changed_reads(last, cat)
    status = "cached" if not reasons and cache.lookup(inputs, cat) is not None else "solve"
    if status == "solve" and not reasons:
        reasons.append("its entry is missing or unreadable")
    addresses = [a for a, _ in last["reads"]]
    return {"status": status, "reasons": reasons, "reads": describe(addresses), "addresses": addresses}


def changed_reads(last: dict | None, cat: Catalog) -> list[str]:
    """The catalog cells the ``last`` solve of a study read (:meth:`StudyCache.last`) whose
    values have changed since, each as ``ADDRESS changed: WAS -> NOW``."""
    return [
        f"{_one(address)} changed: {was} -> {value_at(cat, address)}"
        for address, was in (last or {}).get("reads", [])
        if value_at(cat, address) != was
    ]


def _changed_keys(old: dict, new: dict, prefix: str = "") -> str:
    keys = []
    for k in sorted(set(old) | set(new)):
        a, b = old.get(k), new.get(k)
        if isinstance(a, dict) and isinstance(b, dict):
            inner = _changed_keys(a, b, f"{prefix}{k}.")
            keys += [inner] if inner else []
        elif a != b:
            keys.append(f"{prefix}{k}: {a!r} -> {b!r}")
    text = "; ".join(x for x in keys if x)
    return f" ({text})" if text and not prefix else text
