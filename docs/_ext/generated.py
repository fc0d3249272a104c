"""Pages written from the code and the data at each build, so that they cannot go stale:
every catalog table and column (the schemas of :mod:`sizing.catalog`), every scenario key
(:func:`sizing.scenario.key_reference`), the paper baselines (``data/baselines.csv``, with the
statuses of the last report when ``reports/latest`` holds one) and the benchmarks
(``bench/results.json``)."""

from __future__ import annotations

import csv
import json
from pathlib import Path

DOCS = Path(__file__).resolve().parents[1]
ROOT = DOCS.parent
OUT = DOCS / "generated"


def _cell(v) -> str:
    text = "" if v is None else str(v)
    return text.replace("|", "\\|").replace("\n", " ")


def _table(columns: list[str], rows: list[list]) -> str:
    out = ["| " + " | ".join(columns) + " |", "|" + " --- |" * len(columns)]
    out += ["| " + " | ".join(_cell(v) for v in r) + " |" for r in rows]
    return "\n".join(out) + "\n"


def catalog_schema() -> str:
    from sizing.catalog import SCHEMAS

    parts = []
    for s in SCHEMAS:
        rows = []
        for c in s.columns:
            domain = " / ".join(c.choices) if c.choices else c.expectation()
            rows.append([f"`{c.name}`", c.unit, domain, "yes" if c.required else "no", c.doc])
        key = ", ".join(s.key)
        parts.append(f"### `{s.filename}`\n\n{s.title}; unique key: {key}.\n\n")
        parts.append(_table(["column", "unit", "expected", "required", "meaning"], rows) + "\n")
    return "".join(parts)


def scenario_keys() -> str:
    from sizing.scenario import key_reference

    rows = [[f"`{r['key']}`", r["type"], r["unit"], f"`{r['default']}`", r["doc"]] for r in key_reference()]
    return _table(["key", "type", "unit", "default", "meaning"], rows)


def baselines() -> str:
    latest = ROOT / "reports" / "latest" / "tables" / "baselines.csv"
    with (ROOT / "data" / "baselines.csv").open(newline="", encoding="utf-8") as f:
        papers = {r["id"]: r for r in csv.DictReader(f)}
    checked = {}
    if latest.is_file():
        with latest.open(newline="", encoding="utf-8") as f:
            checked = {r["id"]: r for r in csv.DictReader(f)}
    said = (
        "Statuses from the last report (`reports/latest/tables/baselines.csv`)."
        if checked
        else "No report in `reports/latest` when these pages were built: run `make report`, then `make docs`, "
        "for the model's values and statuses."
    )
    rows = []
    for key, r in papers.items():
        c = checked.get(key, {})
        rows.append(
            [
                f"`{key}`",
                r["seed"],
                r["where"],
                r["quantity"],
                f"{r['value']} {r['unit']}",
                c.get("model", ""),
                c.get("status", ""),
                c.get("note", ""),
            ]
        )
    return said + "\n\n" + _table(["id", "seed", "where", "quantity", "paper", "model", "status", "how"], rows)


def benchmarks() -> str:
    rows = []
    for b in json.loads((ROOT / "bench" / "results.json").read_text()):
        ratio = b.get("ratio")
        rows.append(
            [
                b["name"],
                b.get("target", ""),
                f"{b['ours_s']:.4g} s" if isinstance(b.get("ours_s"), (int, float)) else "",
                f"{b.get('peer', '')} {b['peer_s']:.4g} s" if isinstance(b.get("peer_s"), (int, float)) else "",
                f"{ratio:.3g}" if isinstance(ratio, (int, float)) else "",
                "yes" if b.get("met") else "no",
                b.get("note", ""),
            ]
        )
    return _table(["benchmark", "target", "ours", "beside", "ratio", "met", "note"], rows)


PAGES = {
    "catalog-schema.md": catalog_schema,
    "scenario-keys.md": scenario_keys,
    "baselines.md": baselines,
    "benchmarks.md": benchmarks,
}


def write_all(app=None) -> None:
    OUT.mkdir(exist_ok=True)
    for name, make in PAGES.items():
        text = make()
        path = OUT / name
        if not path.is_file() or path.read_text() != text:  # unchanged pages keep their time stamp
            path.write_text(text)


def setup(app):
    app.connect("builder-inited", write_all)
    return {"parallel_read_safe": True}
