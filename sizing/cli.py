"""The ``sizing`` command.

Exit codes: 0 success (an infeasible design is an answer, not a failure), 2 bad input
(every issue printed as ``file:line: column: message``), 1 a solver or study failure.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import json
import os
import sys
from pathlib import Path

from sizing.errors import InputError, InputIssue, SolverError

EXIT_OK, EXIT_FAIL, EXIT_INPUT = 0, 1, 2


def _print_json(doc) -> None:
    from sizing.results import jsonable

    json.dump(jsonable(doc), sys.stdout, indent=1)
    sys.stdout.write("\n")


def _table(rows: list[dict], columns: list[str]) -> str:
    def fmt(v):
        if isinstance(v, float):
            return f"{v:.4g}"
        return "" if v is None else str(v)

    cells = [[fmt(r.get(c)) for c in columns] for r in rows]
    widths = [max(len(c), *(len(row[i]) for row in cells)) if cells else len(c) for i, c in enumerate(columns)]
    lines = ["  ".join(c.ljust(w) for c, w in zip(columns, widths))]
    lines += ["  ".join(v.ljust(w) for v, w in zip(row, widths)) for row in cells]
    return "\n".join(lines)


# --------------------------------------------------------------------------- commands


def cmd_catalog_check(args) -> int:
    from sizing.catalog import load_catalog
    from sizing.scenario import check_references, load_scenarios

    cat = load_catalog(args.dir)
    scns = load_scenarios(args.dir, cat)
    if issues := check_references(scns, cat):
        raise InputError(issues)
    print(
        f"{args.dir}: catalog valid ({len(cat.components)} components, {len(cat.thrusters)} thrusters, "
        f"{len(cat.propellants)} propellants, {len(cat.energy_storage)} storage units, "
        f"{len(cat.form_factors)} form factors, {len(cat.launch_vehicles)} launch vehicles, "
        f"{len(cat.baselines)} baselines); {len(scns)} scenarios valid"
    )
    return EXIT_OK


def cmd_scenarios(args) -> int:
    from sizing.catalog import load_catalog
    from sizing.scenario import key_reference, load_scenarios

    if args.keys:
        rows = key_reference()
        if args.format == "json":
            _print_json(rows)
        else:
            print(_table(rows, ["key", "type", "unit", "default", "doc"]))
        return EXIT_OK
    cat = load_catalog(args.catalog)
    scns = load_scenarios(args.catalog, cat)
    rows = [{"name": s.name, "kind": s.kind, "description": s.description} for s in scns]
    if args.format == "json":
        _print_json(rows)
    else:
        print(_table(rows, ["name", "kind", "description"]))
    return EXIT_OK


@contextlib.contextmanager
def _stdout_to_stderr():
    """Send everything written to file descriptor 1 (solver libraries such as HiGHS print
    there from C++) to stderr, so that stdout carries only the document."""
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        os.dup2(2, 1)
        yield
    finally:
        sys.stdout.flush()
        os.dup2(saved, 1)
        os.close(saved)


def _store_transfers(res, root) -> bool:
    """Keep the verified transfers of ``res`` (a lunar solve's, or those an LPS chain solved
    at its sized masses) in ``root``'s ``transfers/``; False when one could not be kept."""
    from sizing import transfer_store
    from sizing.studies import lunar

    if res.kind == "lps":
        transfers = res.artifacts.get("chain_transfers", [])
        spatial = res.artifacts.get("spatial_to_store")
        if spatial is not None:  # verified by the chain's arrival (sizing.studies.lunar.spatial.into_plane)
            from sizing.studies.lunar.spatial import keep

            path = keep(root, spatial)
            print(f"stored {path}: the chain's next run flies it as stored", file=sys.stderr)
        if not transfers and spatial is None:
            print(f"{res.scenario}: no transfer was solved at a sized mass, nothing to store", file=sys.stderr)
    else:
        transfers = [res]
    ok = True
    for tr in transfers:
        if tr.sections.get("solver", {}).get("resolved") is False:
            print(f"{tr.scenario}: taken as stored, already in {transfer_store.FOLDER}/", file=sys.stderr)
            continue
        try:
            path = lunar.store(tr, root)
        except ValueError as exc:
            print(f"not stored: {exc}", file=sys.stderr)
            ok = False
            continue
        transfer_store.partial_path(root, tr.scenario).unlink(missing_ok=True)
        print(
            f"stored {path} ({path.stat().st_size / 1e6:.1f} MB): the next solve of this problem starts from it",
            file=sys.stderr,
        )
    return ok


def cmd_solve(args) -> int:
    from sizing import studies
    from sizing.catalog import load_catalog
    from sizing.scenario import load_scenarios

    cat = load_catalog(args.catalog)
    (scn,) = load_scenarios(args.catalog, cat, [args.scenario])
    if args.resolve_stored and scn.kind == "lunar":
        scn = dataclasses.replace(scn, transfer=dataclasses.replace(scn.transfer, resolve_stored=True))
    with _stdout_to_stderr():
        if args.cache:  # through the study cache a report keeps (sizing.cache): solved once
            from sizing.cache import StudyCache, solver_fingerprint
            from sizing.studies.dispatch import solve_study

            res = solve_study(
                scn,
                str(Path(args.catalog).resolve()),
                lambda s: print(s, file=sys.stderr, flush=True),
                cache=StudyCache(args.cache),
                solvers=solver_fingerprint(),
            )
            print(f"{scn.name}: {res.origin} (key {res.key[:12]})", file=sys.stderr)
        else:
            # --store-transfer also keeps a lunar solve's progress after every mesh pass
            # (sizing.transfer_store.save_progress): a stopped solve goes on from it elsewhere
            extra = {"keep_progress": True} if args.store_transfer and scn.kind == "lunar" else {}
            res = studies.run(scn, cat, progress=lambda s: print(s, file=sys.stderr, flush=True), **extra)
        stored_ok = _store_transfers(res, cat.root) if args.store_transfer else True
    if args.format == "json":
        _print_json(res.to_json())
    else:
        print(f"{res.scenario} ({res.kind}): {res.status} in {res.wall_s:.2f} s")
        for k, v in res.summary.items():
            print(f"  {k:24s} {v:.6g}" if isinstance(v, float) else f"  {k:24s} {v}")
        if res.message:
            print(f"  reason: {res.message}")
    if res.status == "error" or not stored_ok:
        return EXIT_FAIL
    return EXIT_OK


def cmd_baselines(args) -> int:
    from sizing import baselines
    from sizing.baselines import counts, counts_text, reconcile
    from sizing.catalog import load_catalog

    cat = load_catalog(args.catalog)
    with _stdout_to_stderr():
        results = baselines.solve_needed(cat, progress=lambda s: print(s, file=sys.stderr, flush=True))
    records = reconcile(cat, baselines.Context(cat, results=results))
    if args.status:
        records = [r for r in records if r.status == args.status]
    if args.format == "json":
        _print_json([r.to_json() for r in records])
    else:
        print(_table([r.to_json() for r in records], ["id", "paper", "model", "unit", "rel_dev", "status"]))
        c = counts(records)
        print(f"\n{counts_text(c)}")
    return EXIT_OK


def cmd_doctor(args) -> int:
    from sizing import doctor

    rep = doctor.run()
    if args.format == "json":
        _print_json(rep)
    else:
        print(f"python   {rep['python']}  pyomo {rep['pyomo']}  ({rep['platform']})")
        print(
            f"ipopt    {rep['ipopt']['version']}  linear solver {rep['ipopt']['linear_solver']}  {rep['ipopt']['path']}"
        )
        print(f"highs    {rep['highs']['version']}  {rep['highs']['path']}")
        for c in rep["checks"]:
            mark = "ok  " if c["ok"] else "FAIL"
            print(
                f"{mark}     {c['problem']}: {c['status']}, objective {c['objective']}, "
                f"expected {c['expected']:.6g}, {c['iterations']} iterations, {c['wall_s']} s"
            )
    return EXIT_OK if rep["ok"] else EXIT_FAIL


def cmd_report(args) -> int:
    from sizing.report.build import build_report

    if args.workers < 1:
        raise InputError([InputIssue("command line", None, "--workers", f"expected at least 1, got {args.workers}")])
    if args.samples is not None and args.samples < 1:
        raise InputError([InputIssue("command line", None, "--samples", f"expected at least 1, got {args.samples}")])
    if args.everything and args.scenario:
        raise InputError([InputIssue("command line", None, "--all", "--all and --scenario exclude each other")])
    if args.explain:
        from sizing.report.run import explain_report

        rows = explain_report(args.out, args.catalog, args.scenario or None, args.everything, args.cache)
        if args.format == "json":
            _print_json(rows)
            return EXIT_OK
        for r in rows:
            after = f", starts from {', '.join(r['starts_from'])}" if r["starts_from"] else ""
            print(
                f"{r['scenario']} ({r['kind']}{after}): "
                + ("cached" if r["status"] == "cached" else "would be solved: " + "; ".join(r["reasons"]))
            )
            if r.get("stored_start") and r["status"] != "cached":
                print(f"    starts from {r['stored_start']}")
            for line in r["reads"]:
                print(f"    reads {line}")
        return EXIT_OK
    out = build_report(
        args.out,
        args.catalog,
        args.scenario or None,
        workers=args.workers,
        everything=args.everything,
        cache_dir=args.cache,
        fresh=args.fresh,
        samples=args.samples,
        use_cache=not args.no_cache,
        scheduler=args.scheduler,
    )
    for r in out.failed:
        print(f"failed: {r.scenario}: {r.message}", file=sys.stderr)
    return EXIT_OK if out.ok else EXIT_FAIL


def _check_scheduler(args) -> None:
    if args.scheduler:
        try:
            import distributed  # noqa: F401
        except ImportError:
            raise InputError(
                [
                    InputIssue(
                        args.spec,
                        None,
                        "--scheduler",
                        "running on a Dask cluster needs the dask extra: pip install -e '.[dask]'",
                    )
                ]
            ) from None


def _run_on_executor(args, banner: str, run, write):
    """Check the executor and the output folder (before anything is solved), run
    ``run(scheduler=, workers=, progress=)`` with its progress on stderr, then ``write``
    the result under ``args.out``: ``(result, folder)``."""
    from sizing.files import ensure_writable

    _check_scheduler(args)
    ensure_writable(args.out, "--out")
    where = f"Dask cluster {args.scheduler}" if args.scheduler else f"{args.workers} local processes"
    print(f"{banner} on {where}", file=sys.stderr)
    with _stdout_to_stderr():
        result = run(
            scheduler=args.scheduler, workers=args.workers, progress=lambda s: print(s, file=sys.stderr, flush=True)
        )
        return result, write(result, args.out)


def cmd_uncertainty(args) -> int:
    from sizing import uncertainty as U
    from sizing.catalog import load_catalog

    cat = load_catalog(args.catalog)
    path = Path(args.spec)
    if not path.exists() and path.suffix != ".toml":  # a name: the catalog folder's file of that name
        path = Path(args.catalog) / "uncertainty" / f"{args.spec}.toml"
    spec = U.load_uncertainty(path, cat, args.catalog)
    if args.samples is not None or args.seed is not None:
        import dataclasses

        spec = dataclasses.replace(
            spec,
            samples=spec.samples if args.samples is None else args.samples,
            seed=spec.seed if args.seed is None else args.seed,
        )
    result, folder = _run_on_executor(
        args,
        f"uncertainty {spec.name}: {spec.samples} samples of {spec.base} (seed {spec.seed})",
        lambda **kw: U.run_uncertainty(spec, args.catalog, **kw),
        U.write_uncertainty,
    )
    doc = result.to_json()
    st = doc["statistics"]
    print(
        f"uncertainty {spec.name}: {st['flown']} samples flown, {st['failed']} failed, in {result.wall_s:.1f} s "
        f"({result.executor}); written to {folder}",
        file=sys.stderr,
    )
    if args.format == "json":
        _print_json(doc)
    else:
        print(_table(U.summary_rows(doc), list(U.summary_rows(doc)[0])))
    return EXIT_OK


def cmd_sweep(args) -> int:
    from sizing import sweep as SW
    from sizing.catalog import load_catalog

    cat = load_catalog(args.catalog)
    spec = SW.load_sweep(args.spec, cat, args.catalog)
    n = len(spec.points())
    result, folder = _run_on_executor(
        args,
        f"sweep {spec.name}: {n} points of {spec.base}",
        lambda **kw: SW.run_sweep(spec, args.catalog, **kw),
        SW.write_sweep,
    )
    failed = [r for r in result.rows if r["status"] == "error"]
    print(
        f"sweep {spec.name}: {n} points in {result.wall_s:.1f} s ({result.executor}); {len(failed)} failed; "
        f"written to {folder} (the next `sizing report --out {args.out}` includes it)",
        file=sys.stderr,
    )
    if args.format == "json":
        _print_json(result.to_json())
    else:
        cols = [a.key for a in spec.axes] + ["status"] + list(spec.metrics)
        print(_table(result.rows, cols))
    return EXIT_OK


# --------------------------------------------------------------------------- parser


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="sizing",
        description=(
            "Mission and vehicle sizing for small spacecraft with electric propulsion. "
            "Exit codes: 0 ok, 1 solver or study failure, 2 bad input."
        ),
    )
    sub = p.add_subparsers(dest="command", required=True)

    def catalog_opt(sp):
        sp.add_argument(
            "--catalog",
            default="data",
            metavar="DIR",
            help="catalog folder with the CSVs and scenarios/ (default: data)",
        )

    def format_opt(sp):
        sp.add_argument("--format", choices=("text", "json"), default="text", help="output format")

    sp = sub.add_parser("report", help="solve the scenarios and write the design-sizing report")
    sp.add_argument("--out", default="reports", metavar="DIR", help="output folder (default: reports)")
    catalog_opt(sp)
    sp.add_argument("--scenario", action="append", metavar="NAME", help="only this scenario (repeatable)")
    sp.add_argument(
        "--all",
        action="store_true",
        dest="everything",
        help="every scenario, also those marked in_default_report = false (the lunar transfers and the LPS chain)",
    )
    sp.add_argument(
        "--workers",
        type=int,
        default=2,
        help="studies solved at once, in local processes (default 2; 1 = in this process)",
    )
    sp.add_argument(
        "--cache", metavar="DIR", help="study cache folder (default: OUT/.cache); share one between reports"
    )
    sp.add_argument("--fresh", action="store_true", help="solve every study again (and refresh the cache)")
    sp.add_argument(
        "--samples", type=int, metavar="N", help="Monte Carlo samples of each uncertainty file (default: the file's)"
    )
    sp.add_argument("--no-cache", action="store_true", help="neither read nor write the study cache")
    sp.add_argument(
        "--explain",
        action="store_true",
        help="solve nothing: list each study's dependencies and why it would be solved again",
    )
    sp.add_argument("--scheduler", metavar="tcp://HOST:PORT", help="solve the studies on this Dask distributed cluster")
    format_opt(sp)
    sp.set_defaults(fn=cmd_report)

    sp = sub.add_parser(
        "solve",
        help="solve one scenario",
        epilog="A stopped lunar solve resumes from its last converged mass step or mesh pass, kept in "
        "$SIZING_CHECKPOINTS (default ~/.cache/sizing/checkpoints; 'off' keeps none).",
    )
    sp.add_argument("scenario", help="scenario name (a file data/scenarios/NAME.toml)")
    sp.add_argument(
        "--cache", metavar="DIR", help="take the result from this study cache (a report's is <out>/.cache), or store it"
    )
    sp.add_argument(
        "--resolve-stored",
        action="store_true",
        help="lunar: solve a stored transfer of the same problem again (both meshes) instead of only "
        "re-propagating its split (the scenario's transfer.resolve_stored)",
    )
    sp.add_argument(
        "--store-transfer",
        action="store_true",
        help="lunar: keep the verified transfer in <catalog>/transfers/NAME.npz; the next solve of the "
        "same problem starts from it (and verifies it again); until then, the progress after every "
        "mass step and mesh pass in <catalog>/transfers/partial/NAME.npz, where a stopped solve goes on",
    )
    catalog_opt(sp)
    format_opt(sp)
    sp.set_defaults(fn=cmd_solve)

    sp = sub.add_parser("sweep", help="run a sensitivity sweep (a TOML of axes over a base scenario)")
    sp.add_argument("spec", help="sweep file, e.g. data/sweeps/spiral-power-mass.toml")
    sp.add_argument("--scheduler", metavar="tcp://HOST:PORT", help="run on this Dask distributed cluster")
    sp.add_argument("--workers", type=int, default=2, help="local processes (default 2; 1 = serial)")
    sp.add_argument("--out", default="reports", metavar="DIR", help="report folder (default: reports)")
    catalog_opt(sp)
    format_opt(sp)
    sp.set_defaults(fn=cmd_sweep)

    sp = sub.add_parser("uncertainty", help="Monte Carlo of a design (a TOML of uncertain inputs over a scenario)")
    sp.add_argument(
        "spec", help="uncertainty file, or the name of one in <catalog>/uncertainty/ (e.g. sizing-3u-default)"
    )
    sp.add_argument("--samples", type=int, help="sample count (default: the file's)")
    sp.add_argument("--seed", type=int, help="random seed (default: the file's)")
    sp.add_argument("--scheduler", metavar="tcp://HOST:PORT", help="run on this Dask distributed cluster")
    sp.add_argument("--workers", type=int, default=2, help="local processes (default 2; 1 = serial)")
    sp.add_argument("--out", default="reports", metavar="DIR", help="report folder (default: reports)")
    catalog_opt(sp)
    format_opt(sp)
    sp.set_defaults(fn=cmd_uncertainty)

    sp = sub.add_parser("baselines", help="paper baselines against the model")
    catalog_opt(sp)
    format_opt(sp)
    sp.add_argument("--status", choices=("reproduced", "explained", "open"), help="only this status")
    sp.set_defaults(fn=cmd_baselines)

    sp = sub.add_parser("catalog", help="catalog tools")
    csub = sp.add_subparsers(dest="catalog_command", required=True)
    cp = csub.add_parser("check", help="validate a catalog folder and its scenarios")
    cp.add_argument("dir", nargs="?", default="data", help="catalog folder (default: data)")
    cp.set_defaults(fn=cmd_catalog_check)

    sp = sub.add_parser("scenarios", help="list the scenarios (or, with --keys, every scenario key)")
    catalog_opt(sp)
    format_opt(sp)
    sp.add_argument("--keys", action="store_true", help="print the scenario keys with types and defaults")
    sp.set_defaults(fn=cmd_scenarios)

    sp = sub.add_parser("doctor", help="show the solvers in use and solve a tiny NLP and MINLP")
    format_opt(sp)
    sp.set_defaults(fn=cmd_doctor)
    return p


class _Stderr:
    """Writes to whatever ``sys.stderr`` is at the time (it may be replaced, e.g. in tests)."""

    def write(self, text):
        return sys.stderr.write(text)

    def flush(self):
        sys.stderr.flush()


def _pyomo_logs_to_stderr() -> None:
    """Pyomo logs to stdout by default, which would corrupt ``--format json`` output."""
    import logging

    for h in logging.getLogger("pyomo").handlers:
        if isinstance(h, logging.StreamHandler) and not isinstance(h.stream, _Stderr):
            h.setStream(_Stderr())


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    import pyomo.environ  # noqa: F401  (installs pyomo's log handler, redirected next)

    _pyomo_logs_to_stderr()
    try:
        code = args.fn(args)
        sys.stdout.flush()  # a full disk or closed pipe shows here, not at exit
        return code
    except InputError as exc:
        for issue in exc.issues:
            print(issue, file=sys.stderr)
        print(f"{len(exc.issues)} input problem(s); nothing was solved or written", file=sys.stderr)
        return EXIT_INPUT
    except SolverError as exc:
        print(f"solver failure: {exc}", file=sys.stderr)
        return EXIT_FAIL
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # output piped into `head` and the like
        sys.stderr.close()
        return EXIT_OK
    except OSError as exc:  # disk full, permission: a message, never a traceback
        where = exc.filename or "standard output"
        print(f"cannot write {where}: {exc.strerror or exc}", file=sys.stderr)
        sys.stdout = open(os.devnull, "w")  # nothing left to flush at exit
        return EXIT_FAIL


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
