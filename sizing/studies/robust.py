"""Sizing to a probability: the best design that stays feasible under its uncertainty.

A sizing scenario with ``[objective] probability = 0.9`` (and ``uncertainty``, the file of
the spreads) asks for the best design (cells, form factor, storage, propellant and its
load, the strategy) that flies feasibly, within ``max_escape_days`` if set, in at least
that share of the uncertain cases.

Method: an outer search on the propellant margin with common random numbers. The samples
are drawn once (``samples``, ``seed``) and every round flies the same draws:

1. size with the standard's margins plus an extra delta-V margin (the first round: none),
   by the ordinary sizing study (MINLP, or the perigee candidates);
2. fly every sample on that design with its load (:func:`sizing.uncertainty.run_sample`);
3. each sample's least load follows in closed form from its flight
   (:func:`formulations.core.propulsion.required_load`: the share of the wet mass it burns
   does not depend on the load), so the load that makes the required count of samples
   feasible is an order statistic; a sample that fails anything else (eclipse energy,
   time) fails whatever the load;
4. the extra margin that loads exactly that much is the next round's; the rounds stop when
   the design meets the count and its load no longer moves.

Why not a sample-average approximation inside the MINLP: a sample's feasibility needs its
flight orbit by orbit (eclipses, fade, a perigee design's burns), far from the MINLP's
algebra, and the propellant, where most samples fail, enters the design only through the
load. Solving the MINLP again at the margin lets it make room (fewer cells, another form
factor) and keeps every choice on the verified sizing path.

The count asked of the samples is ``N (p + z sqrt(p (1 - p) / N))`` with ``z`` of the
scenario's ``confidence``, so that the probability holds with that one-sided confidence
rather than only on these draws; the chosen design is then flown on ``fresh_samples``
drawn with another seed, and that estimate, with its standard error, is the one reported.
"""

from __future__ import annotations

import dataclasses
import math
import time
from pathlib import Path
from typing import Callable

import numpy as np

from formulations.core.propulsion import required_load
from sizing.catalog import Catalog
from sizing.errors import InputError, InputIssue
from sizing.results import Binding, StudyResult
from sizing.scenario import Scenario

FLIGHT_METRICS = ("escape_days", "propellant_kg", "m0_kg")
"""What each sample's flight must report: the time, and what it burns of its wet mass."""
MAX_ROUNDS = 6
"""Most sizing rounds: each is one sizing solve and one flight of every sample."""
LOAD_SETTLED = 1e-2
"""A round that meets the count and whose needed load is within this share of its own load
ends the search (1 % of a 2 kg load is 20 g, less than the spread of one sample's need)."""


@dataclasses.dataclass(frozen=True)
class Round:
    """One round of the search: the margin tried, the design it gave, what its samples showed."""

    extra: float
    design: dict
    objective: float | None
    loaded_kg: float
    dry_kg: float
    feasible: int
    samples: int
    needed_kg: float
    other: dict[str, int]
    loads_kg: tuple[float, ...]
    """Each sample's least load (inf: it fails something a load cannot mend)."""


def required_count(p: float, confidence: float, n: int) -> int:
    """Samples of ``n`` that must be feasible to show probability ``p`` with this one-sided
    confidence (the normal approximation of the binomial); at most ``n``."""
    from scipy.stats import norm

    if p <= 0:
        return 0
    z = float(norm.ppf(confidence))
    need = n * (p + z * math.sqrt(p * (1 - p) / n))
    return min(n, math.ceil(need - 1e-9))


def share(k: int, n: int, confidence: float = 0.95) -> dict:
    """A probability estimated from ``k`` of ``n``: the estimate, its standard error and the
    one-sided Wilson lower bound at ``confidence``."""
    from scipy.stats import norm

    p = k / n
    z = float(norm.ppf(confidence))
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return {"p": p, "se": math.sqrt(p * (1 - p) / n), "count": k, "n": n, "lower": max(0.0, centre - half)}


def sample_loads(rows: list[dict], dry_kg: float, residual: float, max_days: float) -> tuple[np.ndarray, dict]:
    """Each sample's least load, kg (inf when it fails something else), and how many samples
    fail each other constraint. A sample flown with too little propellant still reports what
    it burns, so its load follows as well."""
    loads = np.full(len(rows), np.inf)
    other: dict[str, int] = {}
    for i, r in enumerate(rows):
        binds = [b for b in (r.get("binding") or "").split("; ") if b]
        others = [b for b in binds if b != "propellant"]
        late = max_days > 0 and (r.get("escape_days") or math.inf) > max_days
        if r["status"] == "error" or others or late or r.get("m0_kg") is None:
            why = others or ([f"escape within {max_days:g} d"] if late else [r.get("message") or "flight failed"])
            for b in why:
                other[b] = other.get(b, 0) + 1
            continue
        loads[i] = float(required_load(dry_kg, r["propellant_kg"] / r["m0_kg"], residual))
    return loads, dict(sorted(other.items(), key=lambda kv: -kv[1]))


def needed_load(loads: np.ndarray, count: int) -> float:
    """The least load with which ``count`` samples are feasible (inf: not enough samples can
    be mended by propellant)."""
    finite = np.sort(loads[np.isfinite(loads)])
    return float(finite[count - 1]) if 0 < count <= finite.size else (0.0 if count == 0 else math.inf)


def extra_for_load(load_kg: float, dry_kg: float, dv: float, c: float, mg) -> float:
    """The extra delta-V margin (fraction of ``dv``) with which the propellant loaded on
    ``dry_kg`` is ``load_kg`` (:func:`~formulations.core.propulsion.margined_load` inverted);
    never below 0: the standard's margin is the floor."""
    k = load_kg / (dry_kg * (1 + mg.residual) + mg.residual * load_kg)
    dv_load = c * math.log1p(k)
    standard = mg.dv_load(dv) - mg.extra * dv
    return max(0.0, float((dv_load - standard) / dv))


def with_extra(scn: Scenario, extra: float) -> Scenario:
    """The scenario sized on its nominal inputs with this extra delta-V margin."""
    return dataclasses.replace(
        scn,
        objective=dataclasses.replace(scn.objective, probability=0.0),
        margins=dataclasses.replace(scn.margins, extra_pct=100.0 * extra),
    )


def uncertainty_spec(scn: Scenario, cat: Catalog):
    """The uncertainty file the scenario names, read against the catalog."""
    from sizing.uncertainty import load_uncertainty

    name = scn.objective.uncertainty
    path = Path(cat.root) / "uncertainty" / f"{name}.toml"
    if not name or not path.is_file():
        raise InputError(
            [
                InputIssue(
                    str(scn.path),
                    None,
                    "objective.uncertainty",
                    f"expected an uncertainty file of {Path(cat.root) / 'uncertainty'} for a sizing to a "
                    f"probability, got {name!r}",
                )
            ]
        )
    return load_uncertainty(path, cat, cat.root)


def fly(root: str, flight: Scenario, spec, draws: np.ndarray, *, workers: int, scheduler, progress, what: str):
    """Every sample's flight of one design (common draws): rows in draw order."""
    from sizing.sweep import run_all
    from sizing.uncertainty import run_sample

    metrics = tuple(dict.fromkeys(spec.metrics + FLIGHT_METRICS))
    args = [(root, flight, spec.inputs, tuple(map(float, d)), metrics) for d in draws]
    rows: list[dict | None] = [None] * len(args)
    step, t0 = max(1, len(args) // 4), time.perf_counter()

    def done(i, row):
        rows[i] = {"sample": i + 1, **{inp.label: float(v) for inp, v in zip(spec.inputs, draws[i])}, **row}
        n = sum(r is not None for r in rows)
        if n % step == 0 or n == len(args):
            progress(f"    {what}: {n}/{len(args)} samples flown ({time.perf_counter() - t0:.0f} s)")

    run_all(run_sample, args, done, workers=workers, scheduler=scheduler)
    return rows


def _feasible(row: dict, max_days: float) -> bool:
    return row["status"] == "optimal" and (max_days <= 0 or (row.get("escape_days") or math.inf) <= max_days)


def _choices(res: StudyResult) -> dict:
    d = res.sections.get("design", {})
    return {k: d.get(k) for k in ("form_factor", "storage", "n_storage_units", "propellant", "strategy", "thruster")}


def solve(
    scn: Scenario,
    cat: Catalog,
    progress: Callable[[str], None] = lambda s: None,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    **_,
) -> StudyResult:
    """The best design whose probability of a feasible flight is at least the scenario's
    target (the module docstring says how). The samples fly on ``workers`` processes (by
    default two, or one inside a pool task: a report's studies already share the cores)."""
    import multiprocessing

    if workers is None:
        workers = 1 if multiprocessing.parent_process() is not None else 2
    from sizing.studies import design as sizing_study
    from sizing.studies.escape import useful_exhaust_velocity
    from sizing.uncertainty import flight_scenario, loaded_propellant
    from sizing.vehicle import assemble, propellant_margins

    t0 = time.perf_counter()
    o = scn.objective
    spec = dataclasses.replace(uncertainty_spec(scn, cat), samples=o.samples, seed=o.seed)
    draws = spec.draws()
    count = required_count(o.probability, o.confidence, o.samples)
    max_days = o.max_escape_days
    root = str(Path(cat.root).resolve())
    rounds: list[Round] = []
    results: list[StudyResult] = []
    extra, best = 0.0, None
    progress(
        f"  sizing to P >= {o.probability:g}: {count} of {o.samples} samples must fly "
        f"(confidence {o.confidence:g}), then {o.fresh_samples} fresh ones"
    )
    for k in range(MAX_ROUNDS):
        s = with_extra(scn, extra)
        res = sizing_study.solve(s, cat, progress)
        if res.status != "optimal":
            if not rounds:
                return res  # no nominal design: the ordinary answer says what binds
            return _no_design(scn, res, rounds, count, t0)
        mg = propellant_margins(s, cat)
        loaded = loaded_propellant(res.summary)
        dry = float(res.summary["m0_kg"]) - loaded
        rows = fly(
            root,
            flight_scenario(s, res),
            spec,
            draws,
            workers=workers,
            scheduler=scheduler,
            progress=progress,
            what=f"round {k + 1}",
        )
        loads, other = sample_loads(rows, dry, mg.residual, max_days)
        ok = sum(_feasible(r, max_days) for r in rows)
        need = needed_load(loads, count)
        r = Round(
            extra,
            _choices(res),
            res.summary.get("objective", {}).get("value"),
            loaded,
            dry,
            ok,
            len(rows),
            need,
            other,
            tuple(map(float, loads)),
        )
        rounds.append(r)
        results.append(res)
        d = r.design
        progress(
            f"  round {k + 1}: extra delta-V margin {100 * extra:.2f} %, {d['n_storage_units']} x {d['storage']}, "
            f"{d['propellant']}, {d['form_factor']}, {d['strategy']}: {loaded:.4f} kg loaded, {ok}/{len(rows)} "
            f"feasible (need {count}); the count needs {need:.4f} kg"
        )
        better = best is None or (r.objective, r.loaded_kg) < (rounds[best].objective, rounds[best].loaded_kg)
        if ok >= count and better:
            best = k
        if not math.isfinite(need):
            break
        veh = assemble(s, cat, propellant=d["propellant"], thruster=d["thruster"])
        nxt = extra_for_load(need, dry, float(res.summary["dv_kms"]) * 1e3, useful_exhaust_velocity(s, veh), mg)
        settled = abs(need - loaded) <= LOAD_SETTLED * loaded
        if (ok >= count and settled) or any(abs(nxt - q.extra) <= 1e-9 for q in rounds):
            break
        extra = nxt
    if best is None:
        return _unreachable(scn, results[-1], rounds, count, t0)
    return _answer(scn, results[best], rounds, best, count, spec, root, workers, scheduler, progress, t0)


def _answer(scn, res, rounds, best, count, spec, root, workers, scheduler, progress, t0) -> StudyResult:
    """The chosen design, checked on fresh samples."""
    from sizing.uncertainty import flight_scenario

    o = scn.objective
    r = rounds[best]
    fresh_spec = dataclasses.replace(spec, samples=o.fresh_samples, seed=o.seed + 1)
    s = with_extra(scn, r.extra)
    fresh = fly(
        root,
        flight_scenario(s, res),
        spec,
        fresh_spec.draws(),
        workers=workers,
        scheduler=scheduler,
        progress=progress,
        what="fresh samples",
    )
    k_fresh = sum(_feasible(x, o.max_escape_days) for x in fresh)
    fresh_share = share(k_fresh, len(fresh), o.confidence)
    progress(
        f"  fresh samples (seed {o.seed + 1}): {k_fresh}/{len(fresh)} feasible, P = {fresh_share['p']:.3f} "
        f"+- {fresh_share['se']:.3f}"
    )
    out = dataclasses.replace(res, scenario=scn.name)
    out.summary = {
        **res.summary,
        "probability_target": o.probability,
        "probability": fresh_share["p"],
        "probability_se": fresh_share["se"],
        "probability_lower": fresh_share["lower"],
        "probability_in_sample": r.feasible / r.samples,
        "extra_dv_margin_pct": 100.0 * r.extra,
    }
    out.sections = {
        **res.sections,
        "robust": _document(scn, rounds, best, count, fresh_share, fresh, spec.base),
    }
    if fresh_share["p"] < o.probability:
        out.message = (
            f"the fresh samples show P = {fresh_share['p']:.3f} +- {fresh_share['se']:.3f}, below the target "
            f"{o.probability:g} (the sized samples showed {r.feasible}/{r.samples})"
        )
    out.wall_s = time.perf_counter() - t0
    return out


def _document(scn, rounds, best, count, fresh_share, fresh_rows, base: str) -> dict:
    """What the report shows: the rounds, the chosen one, the fresh check and the curve of
    probability against load on the chosen design's samples."""
    r = rounds[best]
    loads = np.array(r.loads_kg)
    finite = np.sort(loads[np.isfinite(loads)])
    grid = np.unique(np.concatenate([[0.0], finite, [r.loaded_kg]])) if finite.size else np.array([r.loaded_kg])
    return {
        "target": scn.objective.probability,
        "confidence": scn.objective.confidence,
        "uncertainty": scn.objective.uncertainty,
        "base": base,
        "samples": r.samples,
        "seed": scn.objective.seed,
        "required_count": count,
        "chosen_round": best + 1,
        "rounds": round_rows(rounds),
        "fresh": {**fresh_share, "seed": scn.objective.seed + 1},
        "fresh_binding": _binding_counts(fresh_rows),
        "curve": {
            "load_kg": grid.tolist(),
            "probability": [float(np.sum(finite <= g * (1 + 1e-12)) / r.samples) for g in grid],
        },
    }


def round_rows(rounds: list[Round]) -> list[dict]:
    """The rounds of a search as table rows."""
    return [
        {
            "round": i + 1,
            "extra_dv_margin_pct": 100.0 * q.extra,
            **q.design,
            "objective": q.objective,
            "propellant_loaded_kg": q.loaded_kg,
            "dry_mass_kg": q.dry_kg,
            "feasible": q.feasible,
            "samples": q.samples,
            "load_needed_kg": q.needed_kg,
            "fails_whatever_the_load": "; ".join(f"{b} ({n})" for b, n in q.other.items()),
        }
        for i, q in enumerate(rounds)
    ]


def _binding_counts(rows) -> dict[str, int]:
    out: dict[str, int] = {}
    for r in rows:
        for b in filter(None, (r.get("binding") or "").split("; ")):
            out[b] = out.get(b, 0) + 1
    return dict(sorted(out.items(), key=lambda kv: -kv[1]))


def _unreachable(scn, res, rounds, count, t0) -> StudyResult:
    """No load reaches the count: the samples that fail something else bind. The binding
    compares the share asked with the best share that flew; the message gives each round."""
    r = max(rounds, key=lambda q: int(np.isfinite(np.array(q.loads_kg)).sum()))
    flew = max(q.feasible for q in rounds) / r.samples
    worst = next(iter(r.other.items()), ("propellant (no load suffices)", r.samples - r.feasible))
    tried = "; ".join(
        f"{q.design['n_storage_units']} x {q.design['storage']} with {q.loaded_kg:.3f} kg: {q.feasible} fly, "
        + ", ".join(f"{n} break {b}" for b, n in q.other.items())
        + (
            f", and the {q.needed_kg:.3f} kg that {count} need leave room for fewer cells"
            if math.isfinite(q.needed_kg) and q.needed_kg > q.loaded_kg
            else ""
        )
        for q in rounds
    )
    binding = [
        Binding(
            f"samples flying feasibly (of {r.samples}, for P >= {scn.objective.probability:g})",
            count,
            flew * r.samples,
            "samples",
            f"{worst[1]} of {r.samples} samples break {worst[0]} whatever the propellant load",
        )
    ]
    return StudyResult(
        scn.name,
        "sizing",
        "infeasible",
        {"objective": res.summary.get("objective"), "probability_target": scn.objective.probability},
        sections={"robust": _partial(scn, rounds, count)},
        binding=binding,
        message=f"no design reaches P >= {scn.objective.probability:g} ({count} of {r.samples} samples): {tried}",
        wall_s=time.perf_counter() - t0,
    )


def _partial(scn, rounds, count) -> dict:
    """The search's document when it found no design: what the report shows."""
    return {
        "target": scn.objective.probability,
        "confidence": scn.objective.confidence,
        "uncertainty": scn.objective.uncertainty,
        "samples": scn.objective.samples,
        "seed": scn.objective.seed,
        "required_count": count,
        "rounds": round_rows(rounds),
    }


def _no_design(scn, res, rounds, count, t0) -> StudyResult:
    """The load the probability needs fits no design: the sizing's own binding says why."""
    need = rounds[-1].needed_kg
    return StudyResult(
        scn.name,
        "sizing",
        "infeasible",
        {"objective": res.summary.get("objective"), "probability_target": scn.objective.probability},
        sections={**res.sections, "robust": _partial(scn, rounds, count)},
        binding=res.binding,
        message=(
            f"the {need:.4f} kg of propellant that P >= {scn.objective.probability:g} needs fits no design: "
            f"{res.message}"
        ),
        wall_s=time.perf_counter() - t0,
    )
