"""The run behind ``sizing report``: which scenarios it solves (:func:`select_scenarios`), what
it would solve again and why (:func:`explain_report`), and solving them with the report's own
cases (the battery-size trade, the Monte Carlo studies) on a local pool or a Dask cluster
(:func:`solve_studies`). :mod:`sizing.report.build` presents what this returns."""

from __future__ import annotations

from pathlib import Path
from typing import Callable, Mapping

from sizing.baseline_checks.escape import P28
from sizing.catalog import Catalog, load_catalog
from sizing.results import StudyResult
from sizing.scenario import Scenario, load_scenarios

TRADE_SCENARIO = P28
"""The scenario whose cell count the battery-size trade (seed 000 Fig. 13) varies."""


def _trade_case(
    scn: Scenario,
    catalog_root: str,
    case: tuple,
    progress=None,
    cache=None,
    solvers: dict | None = None,
    fresh: bool = False,
) -> dict:
    """One Sun geometry of the battery-size trade (a pool task): ``{"rows", "key", "origin"}``."""
    from sizing.cache import cached_call
    from sizing.studies.dispatch import catalog_at, portable, study_inputs, worker_progress
    from sizing.studies.escape import battery_trade

    cat = catalog_at(catalog_root)
    say = progress or worker_progress()

    def rows_of(c):
        rows = battery_trade(scn, c, cases=(case,), progress=say)
        if progress is None:
            for r in rows:
                r["result"] = portable(r["result"])
        return rows

    inputs = study_inputs(scn, cat, {}, solvers, task=f"battery-size trade {case!r}") if cache is not None else None
    rows, key, origin = cached_call(
        cache,
        inputs,
        cat,
        scn.name,
        rows_of,
        fresh=fresh,
        keep=lambda rows: all(r["result"].status != "error" for r in rows),
        stored=lambda rows: [dict(r, result=portable(r["result"])) for r in rows],
    )
    return {"rows": rows, "key": key, "origin": origin}


def _uncertainty_case(
    spec,
    catalog_root: str,
    progress=None,
    cache=None,
    solvers: dict | None = None,
    fresh: bool = False,
    upstream: dict | None = None,
) -> dict:
    """The Monte Carlo of one uncertainty file over its base study's result (a pool task,
    its samples flown one after another): ``{"doc", "key", "origin"}``."""
    from sizing import cache as C
    from sizing.studies.dispatch import catalog_at, worker_progress
    from sizing.uncertainty import cell_values, run_uncertainty, spec_document

    cat = catalog_at(catalog_root)
    base = (upstream or {})[spec.base]
    say = progress or worker_progress()

    def doc_of(c):
        cell_values(c, spec.inputs)  # the cells it varies are read on the traced catalog
        return run_uncertainty(spec, catalog_root, base_result=base, workers=1, progress=say).to_json()

    inputs = None
    if cache is not None and solvers is not None and base.key:
        (scn,) = load_scenarios(catalog_root, cat, [spec.base])
        inputs = C.Inputs(
            C.scenario_document(scn),
            f"uncertainty {C.digest(spec_document(spec))}",
            {spec.base: base.key},
            C.source_fingerprint(),
            solvers,
        )
    doc, key, origin = C.cached_call(cache, inputs, cat, f"uncertainty-{spec.name}", doc_of, fresh=fresh)
    return {"doc": doc, "key": key, "origin": origin}


def solve_studies(
    scenarios: list[Scenario],
    catalog_dir: Path,
    *,
    workers: int,
    progress: Callable[[str], None],
    solved: Mapping[str, StudyResult] | None = None,
    cache=None,
    fresh: bool = False,
    scheduler: str | None = None,
    trade_runs: list | None = None,
    uncertainty: list = (),
    uncertainty_docs: list | None = None,
) -> tuple[list[StudyResult], list[dict] | None]:
    """Every scenario's result (in the scenarios' order) and the battery-size trade's rows
    (when its scenario is among them), solved as tasks in dependency order on ``workers``
    local processes or the Dask cluster at ``scheduler``; with ``cache``
    (:class:`sizing.cache.StudyCache`) a study whose key it holds is not solved.
    ``trade_runs`` receives how each trade case was obtained (origin and key);
    ``uncertainty`` lists Monte Carlo files (:mod:`sizing.uncertainty`) run after their base
    study, whose documents ``uncertainty_docs`` receives."""
    trade_runs = trade_runs if trade_runs is not None else []
    from sizing.studies import dispatch, escape

    solvers = None
    if cache is not None:
        from sizing.cache import solver_fingerprint

        solvers = solver_fingerprint()
    local = progress if workers <= 1 and not scheduler else None
    tasks = dispatch.study_tasks(
        scenarios, catalog_dir, progress=local, solved=solved, cache=cache, solvers=solvers, fresh=fresh
    )
    per = next((s for s in scenarios if s.name == TRADE_SCENARIO), None)
    cases = escape.TRADE_CASES if per is not None else ()
    root = str(Path(catalog_dir).resolve())
    # five perigee solves per case: the longest tasks after the lunar transfers
    tasks += [
        dispatch.Task(
            f"battery-size trade, {c[0]}",
            _trade_case,
            (per, root, c, local, cache, solvers, fresh),
            cost=8.0,
            label="Fig. 13",
        )
        for c in cases
    ]
    names = {s.name for s in scenarios}
    mc = [sp for sp in uncertainty if sp.base in names]
    tasks += [
        dispatch.Task(
            f"uncertainty, {sp.name}",
            _uncertainty_case,
            (sp, root, local, cache, solvers, fresh),
            after=(sp.base,),
            cost=sp.samples / 10,
            label="Monte Carlo",
        )
        for sp in mc
    ]
    n = len(tasks)
    count = {"started": 0, "done": 0}

    def start(t):
        count["started"] += 1
        progress(f"[{count['started']}/{n}] {t.name} ({t.label}) ...")

    def done(t):
        count["done"] += 1
        res = t.result
        if isinstance(res, StudyResult):
            extra = f": {res.message}" if res.message else ""
            how = (
                f"cached (key {res.key[:12]}, solved in {res.wall_s:.2f} s)"
                if res.origin == "cached"
                else f"solved in {res.wall_s:.2f} s"
            )
            progress(f"[{count['done']}/{n} done] {t.name}: {res.status}, {how}{extra}")
        else:
            how = f"cached (key {res['key'][:12]})" if res["origin"] == "cached" else f"solved in {t.wall_s:.1f} s"
            what = f"{len(res['rows'])} solves" if "rows" in res else f"{res['doc']['samples']} samples"
            progress(f"[{count['done']}/{n} done] {t.name}: {what}, {how}")

    out = dispatch.run_tasks(tasks, workers=workers, on_start=start, on_done=done, scheduler=scheduler)
    results = [out[s.name].result for s in scenarios]
    trade = None
    if cases:
        parts = [out[f"battery-size trade, {c[0]}"].result for c in cases]
        trade = [row for p in parts for row in p["rows"]]
        trade_runs.extend(
            {"task": f"battery-size trade, {c[0]}", "origin": p["origin"], "key": p["key"]}
            for c, p in zip(cases, parts)
        )
    for sp in mc:
        part = out[f"uncertainty, {sp.name}"].result
        if uncertainty_docs is not None:
            uncertainty_docs.append(part["doc"])
        trade_runs.append({"task": f"uncertainty, {sp.name}", "origin": part["origin"], "key": part["key"]})
    return results, trade


def select_scenarios(
    catalog_dir: Path, cat: Catalog, names: list[str] | None, everything: bool
) -> tuple[list[Scenario], list[Scenario]]:
    """The scenarios a report solves, in dependency order, and the shipped ones it leaves
    out: those named with the scenarios they start from; else those marked
    ``in_default_report`` (all with ``everything``)."""
    from sizing.studies.dispatch import in_dependency_order, with_dependencies

    every = load_scenarios(catalog_dir, cat, None)
    if names:
        chosen = with_dependencies(load_scenarios(catalog_dir, cat, names), cat)
    elif everything:
        chosen = every
    else:
        chosen = [s for s in every if s.in_default_report]
    picked = {s.name for s in chosen}
    return in_dependency_order(chosen, cat), [s for s in every if s.name not in picked]


def explain_report(
    out_dir: str | Path = "reports",
    catalog_dir: str | Path = "data",
    names: list[str] | None = None,
    everything: bool = False,
    cache_dir: str | Path | None = None,
) -> list[dict]:
    """For every study a report would run: the studies it starts from, the catalog rows its
    last solve read, and whether the cache holds it or why it would be solved again.
    Nothing is solved."""
    from sizing import cache as C
    from sizing.studies.dispatch import dependencies, stored_start, study_inputs

    catalog_dir = Path(catalog_dir)
    cat = load_catalog(catalog_dir)
    scenarios, _ = select_scenarios(catalog_dir, cat, names, everything)
    folder = Path(cache_dir) if cache_dir else Path(out_dir) / ".cache"
    store = C.StudyCache(folder) if folder.is_dir() else None
    solvers = C.solver_fingerprint()
    keys: dict[str, StudyResult] = {}
    rows = []
    for scn in scenarios:
        deps = dependencies(scn, cat)
        inputs = study_inputs(scn, cat, keys, solvers)
        if inputs is None:  # a study it starts from will be solved again, so will it
            last = store.last(scn.name, "study") if store else None
            addresses = [a for a, _ in last["reads"]] if last else []
            why = {
                "status": "solve",
                "reads": C.describe(addresses),
                "addresses": addresses,
                "reasons": [f"{d} (which it starts from) is solved again" for d in deps if not keys[d].key]
                + C.changed_reads(last, cat),
            }
        else:
            why = C.explain(store, scn.name, inputs, cat)
        hit = store.lookup(inputs, cat) if (store and inputs and why["status"] == "cached") else None
        keys[scn.name] = StudyResult(scn.name, scn.kind, "optimal", key=hit.key if hit else "")
        start = stored_start(scn, cat) if scn.kind == "lunar" else None
        rows.append({"scenario": scn.name, "kind": scn.kind, "starts_from": list(deps), "stored_start": start, **why})
    return rows
