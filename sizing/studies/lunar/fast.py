"""A lunar transfer solved in minutes: compiled derivatives and an exact bang-bang throttle.

The transfer NLP is the one of :mod:`formulations.lunar_transfer`, evaluated by
:mod:`formulations.lunar_casadi` and solved by IPOPT in-process
(:mod:`sizing.ipopt_inprocess`). A pass (:func:`bang_bang_pass`) solves it on a fixed mesh
with the throttle's bang-bang structure (:mod:`formulations.lunar_switching`): coasting and
full-thrust arcs fixed on their bounds, the switching segments free; each structure's solve
is capped, and the structure is widened where the fixed throttles' bound multipliers say
leaving a bound would gain, until that gain is below the policy's budget. A changed problem
(thrust, Isp, mass, target radius, time bounds) walks from a neighbour's verified transfer
to its own in steps (:func:`walk`), on the neighbour's first mesh when its switches all move
(:func:`walks_coarse`); a target orbit in another plane (:mod:`formulations.lunar_spatial`)
turns to it in steps of free solves there (:func:`turn`); a problem with no neighbour starts
from the built-in guess with one smooth solve (:func:`solve_from_guess`). The refinement
rule, the every-segment split and the verification of :mod:`sizing.studies.lunar` then
apply unchanged (:func:`refine_from_neighbour`).
"""

from __future__ import annotations

import dataclasses
import functools
import math
import time

import numpy as np

from formulations import lunar_casadi as lc
from formulations import lunar_guess as guess
from formulations import lunar_mesh as lm
from formulations import lunar_spatial as ls
from formulations import lunar_switching as sw
from formulations import lunar_transfer as lt
from formulations import lunar_verify as lv
from formulations.core import pbrfbp as P
from formulations.core.constants import DAY
from sizing import ipopt_inprocess
from sizing.studies.lunar import policy


def bang_bang_pass(
    cfg: lt.TransferConfig,
    start: dict,
    *,
    label: str = "pass",
    progress=lambda s: None,
    max_iter: int = policy.ROUND_MAX_ITER,
    guard_s: float = 3600.0,
    keep_free=None,
    multipliers=None,
) -> dict:
    """Solve ``cfg`` on ``start``'s mesh from its point with the bang-bang structure of its
    throttles, widened until its fixed throttles' first-order gain is below the policy's
    budget (module docstring); ``keep_free`` marks segments free from the first structure on
    (those a coarser pass freed); ``multipliers`` (``lam_x, lam_g`` on this mesh, as
    :func:`formulations.lunar_casadi.carried_multipliers` gives them) start the first
    structure's solve, which goes on from the point alone if it fails from them.

    Returns ``sol`` (the last solution, or None when no round converged), ``ok``,
    ``rounds`` (per round: the structure's counts, iterations, wall time, status, m_f/m_0
    and the segments freed after it), ``keep_free`` (the segments freed by widening),
    ``multipliers`` (those of ``sol``), ``iterations`` and ``wall_s``.
    """
    t0 = time.perf_counter()
    nlp = lc.TransferNLP(cfg, lt.mesh_of(start))
    limits = {"max_iter": max_iter, "tol": 1e-8, "constr_viol_tol": 1e-9, **policy.NO_RESTORATION}
    cold = ipopt_inprocess.Solver(nlp, {**policy.FROM_POINT, **limits})
    warm = ipopt_inprocess.Solver(nlp, {**policy.NEXT_STRUCTURE, **limits})
    z = nlp.pack(start)
    n = nlp.mesh.n_segments
    keep_free = np.zeros(n, bool) if keep_free is None else np.asarray(keep_free, bool).copy()
    rounds, sol, ok, widened, sol_lam = [], None, False, 0, None
    lam = None if multipliers is None else tuple(np.asarray(m, float) for m in multipliers)
    for r in range(policy.MAX_ROUNDS):
        s = sw.structure(nlp.throttles(z), nlp.mesh.phase, keep_free, sides=False)
        lbx, ubx = nlp.bounds_fixing(z, s.coast, s.full, s.fixed_angle_points())

        def run(solver, **given):
            return solver(
                np.clip(z, lbx, ubx),
                lbx,
                ubx,
                nlp.lbg,
                nlp.ubg,
                guard_s=max(1.0, guard_s - (time.perf_counter() - t0)),
                label=f"{label}, structure {r + 1}",
                progress=progress,
                **given,
            )

        tried = 0
        if lam is None:
            res = run(cold)
        else:
            res = run(warm, lam_x0=lam[0], lam_g0=lam[1])
            if not res.ok:  # from the last multipliers it failed: from the point alone
                tried = res.iterations
                res = run(cold)
        rec = {"round": r + 1, **s.counts(), "iterations": tried + res.iterations, "wall_s": res.wall_s}
        rec["status"] = res.status
        rounds.append(rec)
        handed = r + 1 < policy.MAX_ROUNDS and stopped_near(res, policy.HANDED_VIOLATION)
        mf_now = -res.extra["f"] if "f" in res.extra else None
        if handed and settled_since(rounds, mf_now, res.extra.get("violation", np.inf)):
            # two structures in a row stopped on a feasible point whose m_f/m_0 no longer moves:
            # more rounds would only fix a few throttles each (the last one's point is kept)
            z, lam = res.extra["x"], (res.extra["lam_x"], res.extra["lam_g"])
            sol, ok, sol_lam = nlp.unpack(z), True, lam
            rec.update(status=f"stopped at {res.iterations} iterations, m_f/m_0 settled", mf_m0=mf_now)
            progress(
                f"    {label}, structure {r + 1} ({s.counts()['free']} free throttles): stopped after "
                f"{res.iterations} iterations within {res.extra['violation']:.1e} of feasibility, m_f/m_0 "
                f"{mf_now:.6f}, within {policy.SETTLED_GAIN:g} of the last structure's: kept"
            )
            break
        if handed:  # stopped near feasibility: the next structure fixes what reached a bound
            rec["handed_mf_m0"] = mf_now
            z, lam = res.extra["x"], None
            again = sw.settled(nlp.throttles(z), s.free, policy.SETTLED)
            keep_free &= ~again
            rec["status"] = f"stopped at {res.iterations} iterations, handed on"
            rec["settled"] = int(again.sum())
            progress(
                f"    {label}, structure {r + 1} ({s.counts()['free']} free throttles): stopped after "
                f"{res.iterations} iterations (its limit, or a stall short of restoration) within "
                f"{res.extra['violation']:.1e} of feasibility, m_f/m_0 "
                f"{-res.extra['f']:.6f}; {rec['settled']} throttles settled on a bound are fixed for the next"
            )
            continue
        if not res.ok:
            rec["message"] = res.message
            progress(
                f"    {label}, structure {r + 1} ({s.counts()['free']} free throttles): {res.status} after "
                f"{res.iterations} iterations, {res.wall_s:.0f} s ({res.message})"
            )
            break
        z = res.extra["x"]
        lam = (res.extra["lam_x"], res.extra["lam_g"])
        sol, ok, sol_lam = nlp.unpack(z), True, lam
        rec["mf_m0"] = float(sol["mr"][-1])
        pi = nlp.throttles(z)
        lam_pi = res.extra["lam_x"][nlp._pi_slice]
        rec["fixed_gain"] = float(sw.first_order_gain(lam_pi, s).sum())
        if rec["fixed_gain"] < policy.STRUCTURE_GAIN:
            # the fixed throttles' multipliers all (nearly) hold them on their bounds: a KKT
            # point of the whole problem to within the budget, wherever the switches sit
            grow = np.zeros(n, bool)
        else:  # a window reached by its switch grows faster each time it is widened
            grow = sw.moved(pi, s, reach=2**widened) | sw.wants_off(lam_pi, s, policy.STRUCTURE_GAIN)
            widened += 1
        rec["freed"] = int(grow.sum())
        said = f"{rec['freed']} more throttles freed" if grow.any() else "the structure is kept"
        progress(
            f"    {label}, structure {r + 1} ({s.counts()['free']} free throttles): {res.status} after "
            f"{res.iterations} iterations, {res.wall_s:.0f} s, m_f/m_0 {rec['mf_m0']:.6f}, first-order gain of "
            f"the fixed arcs {rec['fixed_gain']:.1e}; {said}"
        )
        # a throttle that settled on a bound inside an arc is fixed again, here and in the next pass
        keep_free = (keep_free & ~sw.settled(pi, s.free, policy.SETTLED)) | grow
        if not grow.any():
            break
    return {
        "sol": sol,
        "ok": ok,
        "rounds": rounds,
        "keep_free": keep_free,
        "multipliers": sol_lam,
        "iterations": sum(x["iterations"] for x in rounds),
        "wall_s": time.perf_counter() - t0,
    }


def free_when_cut(sol: dict, keep, pieces) -> np.ndarray:
    """Segments free from the first structure on once ``sol``'s mesh is cut into ``pieces``:
    those of ``keep`` (on ``sol``'s mesh, or None) and every piece of a segment whose throttle
    is between its bounds, since the switch it averages may sit anywhere inside it."""
    free = sw.switching(lt.segment_throttle(sol))
    return np.repeat(free if keep is None else keep | free, pieces)


def stopped_near(res, violation: float) -> bool:
    """Whether a solve stopped at its iteration limit (or a stall short of restoration) on an
    iterate within ``violation`` of feasibility, which a next solve can go on from."""
    return res.termination == "maxIterations" and res.extra.get("violation", np.inf) <= violation


def settled_since(rounds: list[dict], mf_m0: float | None, violation: float) -> bool:
    """Whether a structure stopped at its iteration limit on ``mf_m0``, within
    :data:`SETTLED_VIOLATION` of feasibility, has settled: the round before it (the last of
    ``rounds`` but this one's record) was handed on too, within :data:`SETTLED_GAIN` of it."""
    before = rounds[-2].get("handed_mf_m0") if len(rounds) >= 2 else None
    return (
        mf_m0 is not None
        and before is not None
        and violation <= policy.SETTLED_VIOLATION
        and abs(mf_m0 - before) < policy.SETTLED_GAIN
    )


def changed(cfg_from: lt.TransferConfig, cfg_to: lt.TransferConfig) -> dict:
    """The inputs in which two problems differ, ``name: (from, to)``."""
    a, b = dataclasses.asdict(cfg_from), dataclasses.asdict(cfg_to)
    return {k: (a[k], b[k]) for k in a if a[k] != b[k]}


def _plane(cfg: lt.TransferConfig, like: lt.TransferConfig) -> tuple[float, float]:
    """Target inclination and RAAN of ``cfg``; a planar one's inclination 0 with ``like``'s RAAN."""
    if ls.is_spatial(cfg):
        return cfg.inclination_rad, cfg.raan_rad
    return 0.0, like.raan_rad if ls.is_spatial(like) else 0.0


def plane_turn(cfg_from: lt.TransferConfig, cfg_to: lt.TransferConfig) -> float:
    """Angle between the two problems' target orbit planes, rad (0 when both are planar)."""
    n = [P.orbit_normal(*_plane(c, o)) for c, o in ((cfg_from, cfg_to), (cfg_to, cfg_from))]
    return float(np.arccos(np.clip(np.dot(n[0], n[1]), -1.0, 1.0)))


def steps(cfg_from: lt.TransferConfig, cfg_to: lt.TransferConfig) -> int:
    """Steps of a walk from ``cfg_from`` to ``cfg_to``: enough that no walked input changes by
    more than :data:`STEP_SHARE` of itself in one, nor the target plane turns by more than
    :data:`PLANE_STEP_RAD`."""
    worst = max(
        (abs(np.log(getattr(cfg_to, k) / getattr(cfg_from, k))) for k in policy.WALKED if getattr(cfg_from, k) > 0),
        default=0.0,
    )
    n_plane = int(np.ceil(plane_turn(cfg_from, cfg_to) / policy.PLANE_STEP_RAD - 1e-9))
    return max(1, int(np.ceil(worst / np.log1p(policy.STEP_SHARE) - 1e-9)), n_plane)


def between(cfg_from: lt.TransferConfig, cfg_to: lt.TransferConfig, share: float) -> lt.TransferConfig:
    """The problem ``share`` (0..1) of the way from ``cfg_from`` to ``cfg_to``: walked inputs
    geometrically in between, the target plane's inclination and RAAN linearly (a planar
    problem's as inclination 0), the others those of ``cfg_to``."""
    if share >= 1:
        return cfg_to
    moved = {k: getattr(cfg_from, k) * (getattr(cfg_to, k) / getattr(cfg_from, k)) ** share for k in policy.WALKED}
    if ls.is_spatial(cfg_to):
        (i0, o0), (i1, o1) = _plane(cfg_from, cfg_to), _plane(cfg_to, cfg_from)
        turn = (o1 - o0 + np.pi) % (2 * np.pi) - np.pi  # the short way round
        moved.update(inclination_rad=i0 + share * (i1 - i0), raan_rad=o0 + share * turn)
    return dataclasses.replace(cfg_to, **moved)


def same_force(sol: dict, cfg_from: lt.TransferConfig, cfg_to: lt.TransferConfig) -> dict:
    """``sol`` (of ``cfg_from``) with every throttle scaled by the ratio of the two problems'
    full-throttle accelerations, clipped to [0, 1]: where it stays below 1 the thrust force,
    the trajectory and the mass ratio's flow are those of ``sol`` exactly (Eq. 3 and the mass
    flow depend on the throttle only through ``pi T_max / m0``), so a stronger or lighter
    spacecraft starts from a feasible point with its full-thrust arcs eased off the bound."""
    ratio = cfg_from.a_max / cfg_to.a_max
    return {**sol, "pi": np.clip(np.asarray(sol["pi"], float) * ratio, 0.0, 1.0)}


def walk(
    cfg_from,
    cfg_to,
    start: dict,
    *,
    progress=lambda s: None,
    guard_s: float = 3600.0,
    max_iter: int = policy.ROUND_MAX_ITER,
) -> dict:
    """From ``start`` (an optimum of ``cfg_from``) to an optimum of ``cfg_to`` on the same
    mesh, in :func:`steps` steps, each a :func:`bang_bang_pass` from the last one's point; a
    step that fails is halved. Returns ``sol`` (None on failure), ``ok``, ``steps`` (per
    step: the share of the way, its rounds' figures), ``message``."""
    t0 = time.perf_counter()
    n = steps(cfg_from, cfg_to)
    share, step, sol, done, keep, lam = 0.0, 1.0 / n, start, [], None, None
    while share < 1.0 - 1e-12:
        nxt = min(1.0, share + step)
        cfg = between(cfg_from, cfg_to, nxt)
        label = f"walk {nxt:.0%} of the way" if n > 1 or nxt < 1 else "re-solve"
        here = between(cfg_from, cfg_to, share)
        started = same_force(sol, here, cfg)  # from its point alone: from the last step's
        # multipliers the 3.5 kg walk's steps failed and started again (2026-12-24 design note)
        # a weaker full throttle must thrust longer: its arcs' ends are freed before the solve
        longer = sw.stretched(lt.segment_throttle(sol), here.a_max / cfg.a_max - 1)
        bb = bang_bang_pass(
            cfg,
            started,
            label=label,
            progress=progress,
            guard_s=guard_s - (time.perf_counter() - t0),
            keep_free=longer if keep is None else keep | longer,
            max_iter=max_iter,
        )
        done.append(
            {
                "share": nxt,
                "ok": bb["ok"],
                "iterations": bb["iterations"],
                "wall_s": bb["wall_s"],
                "rounds": bb["rounds"],
            }
        )
        if bb["sol"] is not None and bb["ok"]:
            share, sol, keep, lam = nxt, bb["sol"], bb["keep_free"], bb["multipliers"]
            continue
        step /= 2
        progress(f"    {label} failed: the walk goes on from {share:.0%} of the way in steps of {step:.1%}")
        if step < policy.MIN_STEP_SHARE or time.perf_counter() - t0 > guard_s:
            return {"sol": None, "ok": False, "steps": done, "message": f"the walk stopped {share:.0%} of the way"}
    return {"sol": sol, "ok": True, "steps": done, "message": "", "keep_free": keep, "multipliers": lam}


def free_solve(
    cfg: lt.TransferConfig,
    start: dict,
    *,
    label: str,
    progress,
    guard_s: float,
    divergence=None,
    max_iter: int = policy.GUESS_MAX_ITER,
    hand_on: bool = False,
):
    """``cfg`` solved on ``start``'s mesh from its point with every throttle free and IPOPT's
    adaptive barrier: a smooth start (a capture law's ramps) led to a local optimum, or
    given up by ``divergence`` (:class:`sizing.solvers.Divergence`). With ``hand_on`` a solve
    stopped at ``max_iter`` within :data:`policy.GUESS_HANDED_VIOLATION` of feasibility gives
    its iterate as the solution, for a bang-bang pass to finish. Returns
    ``(result, solution or None, record)``."""
    nlp = lc.TransferNLP(cfg, lt.mesh_of(start))
    options = {**policy.IPOPT_OPTIONS, "tol": 1e-8, "max_iter": max_iter}
    res = ipopt_inprocess.Solver(nlp, options)(
        nlp.pack(start),
        nlp.lbx,
        nlp.ubx,
        nlp.lbg,
        nlp.ubg,
        guard_s=guard_s,
        label=label,
        progress=progress,
        divergence=divergence,
    )
    rec = {"round": 0, "free": nlp.mesh.n_segments, "iterations": res.iterations, "wall_s": res.wall_s}
    rec["status"] = res.status
    handed = hand_on and stopped_near(res, policy.GUESS_HANDED_VIOLATION)
    if not res.ok and not handed:
        rec["message"] = res.message
        return res, None, rec
    sol = nlp.unpack(res.extra["x"])
    if handed:
        rec["status"] = f"stopped at {res.iterations} iterations, handed on"
    rec["mf_m0"] = float(sol["mr"][-1])
    progress(
        f"  {label} ({nlp.mesh.n_segments} segments): {rec['status']} after {res.iterations} iterations, "
        f"{res.wall_s:.0f} s, m_f/m_0 {sol['mr'][-1]:.6f}, largest violation {res.extra['violation']:.1e}"
    )
    return res, sol, rec


def target_changed(cfg_from: lt.TransferConfig, cfg_to: lt.TransferConfig) -> bool:
    """Whether two problems ask for different final orbits (radius or band, Eq. 8)."""
    return (cfg_to.r_target_m, cfg_to.band_m) != (cfg_from.r_target_m, cfg_from.band_m)


def relaid(cfg_from: lt.TransferConfig, cfg: lt.TransferConfig, coarse: dict) -> dict:
    """``coarse`` (an optimum of ``cfg_from``) with its capture phase laid anew for ``cfg``'s
    target orbit: kept down to the join (:func:`formulations.lunar_mesh.capture_join`), the
    capture law flown from there to the new orbit (coasting on it to the shortest time
    allowed when it arrives earlier). Returns ``laid`` (None when the law does not arrive in
    time, with a ``message``), ``join`` (the node), ``t_join_days`` and ``t_arrival_days``."""
    start = same_force(coarse, cfg_from, cfg)
    join = lm.capture_join(start, cfg.r_target_m, policy.RELAY_JOIN_RATIO)
    j = 2 * join
    law = guess.CaptureLaw(
        r_target_m=cfg.r_target_m,
        tol_m=max(20e3, cfg.band_m),
        r_on_m=math.inf,
        t_on_days=0.0,
        efficiency=policy.RELAY_EFFICIENCY,
    )
    clock = functools.partial(cfg.clock, len(lt.PHASES) - 1)
    phi0 = float(start["phi0"])
    state = [float(start[k][j]) for k in ("x", "y", "vx", "vy")]
    t_join = float(start["t"][j])
    m_join = float(start["mr"][j]) * cfg.m0_kg
    sim, reached = guess.capture_from(state, t_join, m_join, phi0, cfg.tmax_N, cfg.isp_s, law, clock, cfg.tf_days[1])
    out = {"laid": None, "join": join, "t_join_days": t_join * P.TU / DAY, "t_arrival_days": sim.y[0, -1] * P.TU / DAY}
    if not reached:
        when = f"{out['t_join_days']:.1f} d did not reach the orbit by {out['t_arrival_days']:.1f} d"
        return {**out, "message": f"the capture law flown from {when}"}
    if out["t_arrival_days"] < cfg.tf_days[0]:
        sim, law = guess.coast_to(sim, phi0, law, cfg.tf_days[0], clock=clock)
    out["laid"] = lm.relaid_capture(start, join, sim.sol, float(sim.t[-1]), law.control, cfg.m0_kg)
    return out


def relay(
    cfg_from: lt.TransferConfig, cfg: lt.TransferConfig, coarse: dict, *, progress=lambda s: None, guard_s: float
) -> dict:
    """:func:`relaid` solved: one solve with every throttle free (:func:`free_solve`), then
    its bang-bang structure on that mesh. A new radius changes the spiral's revolutions and
    with them every switch, which no walk of a fixed structure follows. Returns what
    :func:`walk` returns, with ``join`` (the node)."""
    t0 = time.perf_counter()
    got = relaid(cfg_from, cfg, coarse)
    join, laid = got["join"], got["laid"]
    fail = {"sol": None, "ok": False, "steps": [], "join": join}
    if laid is None:
        return {**fail, "message": got["message"]}
    progress(
        f"  capture laid anew from {got['t_join_days']:.1f} d (node {join}) to the {cfg.r_target_m / 1e3:g} km "
        f"orbit at {got['t_arrival_days']:.1f} d by the capture law: m_f/m_0 {laid['mr'][-1]:.4f}, "
        f"{len(laid['phase'])} segments"
    )
    res, sol, rec = free_solve(
        cfg,
        laid,
        label="re-laid capture, every throttle free",
        progress=progress,
        guard_s=guard_s,
        divergence=policy.RELAY_DIVERGENCE,
    )
    step = {"share": 1.0, "ok": sol is not None, "iterations": res.iterations, "wall_s": time.perf_counter() - t0}
    step.update({"rounds": [rec], "mesh": "re-laid first"})
    if sol is None:
        return {**fail, "steps": [step], "message": f"the re-laid capture: {res.status} ({res.message})"}
    # its bang-bang structure on that mesh, so the finer mesh starts from switches, not ramps
    bb = bang_bang_pass(cfg, sol, label="re-laid capture", progress=progress, guard_s=guard_s - step["wall_s"])
    lam = None
    if bb["ok"]:
        sol, lam = bb["sol"], bb["multipliers"]
    step["rounds"] += bb["rounds"]
    step["iterations"] += bb["iterations"]
    step["wall_s"] = time.perf_counter() - t0
    n = len(sol["phase"])
    out = {"sol": sol, "ok": True, "steps": [step], "message": "", "keep_free": np.zeros(n, bool), "join": join}
    return {**out, "multipliers": lam}


def turn(
    cfg_from: lt.TransferConfig, cfg: lt.TransferConfig, coarse: dict, *, progress=lambda s: None, guard_s: float
) -> dict:
    """From ``coarse`` (an optimum of ``cfg_from`` on its first mesh) to a transfer into
    ``cfg``'s target plane: the plane turned in :func:`steps` steps, each one solve with every
    throttle free from the last step's optimum (a new plane moves where and which way the
    spiral thrusts, which no fixed structure follows), then the bang-bang structure of the
    last. A step given up (:data:`TURN_DIVERGENCE`) is tried again half as far, down to
    :data:`PLANE_STEP_MIN_RAD`. Returns what :func:`walk` returns."""
    t0 = time.perf_counter()
    total = plane_turn(cfg_from, cfg)
    step, at = 1.0 / steps(cfg_from, cfg), 0.0
    sol, done = coarse, []
    while at < 1.0 - 1e-9:  # steps of 1/n add up to 1 only to rounding
        share = 1.0 if at + step > 1.0 - 1e-9 else at + step
        here = between(cfg_from, cfg, share)
        label = f"plane turned {math.degrees(plane_turn(cfg_from, here)):.1f} deg, every throttle free"
        res, got, rec = free_solve(
            here,
            sol,
            label=label,
            progress=progress,
            guard_s=guard_s - (time.perf_counter() - t0),
            divergence=policy.TURN_DIVERGENCE,
        )
        done.append({"share": share, "ok": got is not None, "iterations": res.iterations, "wall_s": res.wall_s})
        done[-1].update({"rounds": [rec], "mesh": "first"})
        if got is None:
            if step * total / 2 < policy.PLANE_STEP_MIN_RAD * (1 - 1e-9) or "wall-clock guard" in res.message:
                return {"sol": None, "ok": False, "steps": done, "message": f"{label}: {res.status} ({res.message})"}
            step /= 2  # from the last step's optimum, half as far
            progress(f"    {label}: {res.status}; the step halved to {math.degrees(step * total):.2f} deg")
            continue
        sol, at = got, share
    bb = bang_bang_pass(cfg, sol, label="turned plane", progress=progress, guard_s=guard_s - (time.perf_counter() - t0))
    lam = None
    if bb["ok"]:
        sol, lam = bb["sol"], bb["multipliers"]
    done[-1]["rounds"] += bb["rounds"]
    done[-1]["iterations"] += bb["iterations"]
    out = {"sol": sol, "ok": True, "steps": done, "message": "", "keep_free": np.zeros(len(sol["phase"]), bool)}
    return {**out, "multipliers": lam}


def walks_coarse(cfg_from: lt.TransferConfig, cfg_to: lt.TransferConfig) -> bool:
    """Whether a change moves the switches so far that the walk is cheaper on the
    neighbour's first mesh: a weaker full throttle (a heavier spacecraft, a weaker
    thruster) lengthens every thrust arc, and a new target orbit (radius or plane) moves
    every arc of the capture spiral. A stronger or lighter one, or another Isp, starts
    feasible (:func:`same_force`) on the finer mesh."""
    weaker = cfg_to.a_max < cfg_from.a_max * (1 - 1e-9)
    return weaker or target_changed(cfg_from, cfg_to) or plane_turn(cfg_from, cfg_to) > 0


def carried(sol: dict, multipliers, pieces):
    """``multipliers`` of ``sol`` moved onto its mesh cut into ``pieces``, or None."""
    if multipliers is None:
        return None
    layout = lc.SPATIAL if "z" in sol else lc.PLANAR
    return lc.carried_multipliers(lt.mesh_of(sol), *multipliers, pieces, layout)


def _record(k: int, kind: str, sol: dict, bb: dict, start: str, est: dict, ratio: np.ndarray) -> dict:
    return {
        "pass": k,
        "kind": kind,
        "segments": int(len(sol["phase"])),
        "segments_per_phase": [int(c) for c in lt.mesh_of(sol).counts],
        "iterations": bb["iterations"],
        "wall_s": bb["wall_s"],
        "status": "optimal" if bb["ok"] else "failed",
        "converged": bool(bb["ok"]),
        "start": start,
        "mf_m0": float(sol["mr"][-1]),
        "structures": len(bb["rounds"]),
        "max_position_jump_km": float(est["position_km"].max()),
        "max_velocity_jump_ms": float(est["velocity_ms"].max()),
        "correction_dv_ms": float(est["velocity_ms"].sum()),
        "segments_over_tolerance": int((ratio > 1).sum()),
    }


def refine_from_neighbour(
    cfg: lt.TransferConfig,
    cfg_from: lt.TransferConfig,
    start: dict,
    tolerance: lv.Tolerance,
    *,
    coarse: dict | None = None,
    progress=lambda s: None,
    guard_s: float = 3600.0,
    max_pieces: int = 4,
    max_refinements: int | None = None,
    round_max_iter: int = policy.ROUND_MAX_ITER,
) -> dict:
    """A transfer of ``cfg`` from ``start``, a verified optimum of the neighbouring problem
    ``cfg_from`` (its mesh before the every-segment split): :func:`walk` to ``cfg`` on that
    mesh, refined where segments are over ``tolerance``'s rule, then every segment split in
    two and solved again, whose change of m_f/m_0 measures the mesh's convergence. Returns
    what :func:`sizing.studies.lunar.refine` returns: ``status`` (``ok`` or ``failed``),
    ``message``, ``sol`` (the split's solution), ``parent``, ``mf_change``, ``passes``,
    ``multipliers`` (None) and ``walk`` (the walk's steps)."""
    t0 = time.perf_counter()

    def left():
        return max(1.0, guard_s - (time.perf_counter() - t0))

    on_coarse = coarse is not None and walks_coarse(cfg_from, cfg)
    walked = None
    if target_changed(cfg_from, cfg):
        base = coarse if coarse is not None else start
        n_capture = int(lt.mesh_of(base).counts[-1])
        if n_capture > policy.RELAY_CAPTURE_SEGMENTS:  # as coarse as a first mesh: the free solve is cheap
            base = lm.coarsened_capture(base, cfg_from, math.ceil(n_capture / policy.RELAY_CAPTURE_SEGMENTS))
        walked = relay(cfg_from, cfg, base, progress=progress, guard_s=left())
        if walked["ok"]:
            coarse, on_coarse = base, True
        else:
            progress(f"  {walked['message']}: the walk goes on from the neighbour instead")
            walked = None
    relaid = walked is not None
    if on_coarse and not relaid:
        progress(f"  the walk runs on the neighbour's first mesh ({len(coarse['phase'])} segments)")
    if walked is None and on_coarse and plane_turn(cfg_from, cfg) > 0:
        walked = turn(cfg_from, cfg, coarse, progress=progress, guard_s=left())
    if walked is None:
        walked = walk(
            cfg_from, cfg, coarse if on_coarse else start, progress=progress, guard_s=left(), max_iter=round_max_iter
        )
    out = {"multipliers": None, "walk": walked["steps"], "passes": [], "walked_on": "first" if on_coarse else "parent"}
    if relaid:
        out["walked_on"] = "first, capture re-laid"
    if not walked["ok"]:
        return {**out, "status": "failed", "message": f"continuation from the neighbour: {walked['message']}"}
    sol, passes = walked["sol"], out["passes"]
    out["walked"] = sol  # the walk's optimum on the mesh it ran on
    if on_coarse:  # cut as finely as the neighbour's refinement of that mesh, solved there once
        pieces = lm.pieces_within(lt.mesh_of(coarse), lt.mesh_of(start))
        if relaid:
            pieces = lm.relaid_pieces(pieces, lt.mesh_of(coarse), walked["join"], len(sol["phase"]))
        # the first mesh's throttles split bang-bang, the pieces about its switches free
        bb = bang_bang_pass(
            cfg,
            lm.resample(sol, cfg, pieces, sharpen=True),
            label="as fine as the neighbour's refined mesh",
            progress=progress,
            guard_s=left(),
            keep_free=free_when_cut(sol, None, pieces),
            multipliers=carried(sol, walked["multipliers"], pieces),
        )
        if not bb["ok"]:
            msg = bb["rounds"][-1].get("message", "")
            return {**out, "status": "failed", "message": f"as fine as the neighbour's refined mesh: {msg}"}
        onto = {k: bb[k] for k in ("ok", "iterations", "wall_s", "rounds")}
        onto["mesh"] = "as fine as the neighbour's refined"
        out["walk"] = walked["steps"] = walked["steps"] + [{"share": 1.0, **onto}]
        sol, walked["keep_free"], walked["multipliers"] = bb["sol"], bb["keep_free"], bb["multipliers"]
    # the walk stands as the first pass: its steps' iterations, time and structures together
    bb = {
        "iterations": sum(x["iterations"] for x in walked["steps"]),
        "wall_s": time.perf_counter() - t0,
        "ok": True,
        "rounds": [r for x in walked["steps"] for r in x["rounds"]],
    }
    origin, keep, lam = "neighbour", walked["keep_free"], walked["multipliers"]
    refinements = policy.MAX_REFINEMENTS if max_refinements is None else max_refinements
    for k in range(refinements + 1):
        est = lv.fast_segment_errors(sol, cfg)
        ratio = tolerance.error_ratio(est)
        passes.append(_record(k + 1, "refine", sol, bb, origin, est, ratio))
        over = ratio > 1
        progress(
            f"  mesh pass {k + 1} ({len(sol['phase'])} segments): m_f/m_0 {sol['mr'][-1]:.6f}, "
            f"{int(over.sum())} segments over the rule"
        )
        if not over.any():
            break
        if k == refinements:
            return {**out, "status": "failed", "message": f"{int(over.sum())} segments still over the rule"}
        pieces = lm.refine_pieces(ratio, max_pieces=max_pieces)
        bb = bang_bang_pass(
            cfg,
            lm.resample(sol, cfg, pieces, sharpen=True),
            label=f"mesh pass {k + 2}",
            progress=progress,
            guard_s=left(),
            keep_free=free_when_cut(sol, keep, pieces),
            multipliers=carried(sol, lam, pieces),
        )
        origin = "resampled"
        if not bb["ok"]:
            return {**out, "status": "failed", "message": f"mesh pass {k + 2}: {bb['rounds'][-1].get('message', '')}"}
        sol, keep, lam = bb["sol"], bb["keep_free"], bb["multipliers"]
    parent = sol
    halves = np.full(len(parent["phase"]), 2)
    bb = bang_bang_pass(
        cfg,
        lm.resample(parent, cfg, halves, sharpen=True),
        label="every-segment split",
        progress=progress,
        guard_s=left(),
        keep_free=free_when_cut(parent, keep, halves),
        multipliers=carried(parent, lam, halves),
    )
    if not bb["ok"]:
        return {**out, "status": "failed", "message": f"every-segment split: {bb['rounds'][-1].get('message', '')}"}
    fine = bb["sol"]
    est = lv.fast_segment_errors(fine, cfg)
    passes.append(_record(len(passes) + 1, "split", fine, bb, "resampled", est, tolerance.error_ratio(est)))
    change = float(fine["mr"][-1] - parent["mr"][-1])
    progress(f"  every-segment split ({len(fine['phase'])} segments): m_f/m_0 {fine['mr'][-1]:.6f} ({change:+.2g})")
    return {**out, "status": "ok", "message": "", "sol": fine, "parent": parent, "mf_change": change}


def solve_from_guess(
    cfg: lt.TransferConfig,
    laid: dict,
    tolerance: lv.Tolerance,
    *,
    progress=lambda s: None,
    guard_s: float = 3600.0,
    max_pieces: int = 4,
    max_refinements: int | None = None,
) -> dict:
    """A transfer of ``cfg`` from the built-in guess ``laid`` (the capture law's trajectory on
    the first mesh): one solve with every throttle free and IPOPT's adaptive barrier (a
    smooth problem: the guess's throttles are the law's ramps), then
    :func:`refine_from_neighbour` from that optimum as from a neighbour of the same problem
    (the bang-bang structure, the refinement rule, the every-segment split). Returns what
    :func:`refine_from_neighbour` returns, with the free solve's record as ``first_solve``."""
    t0 = time.perf_counter()
    res, sol, rec = free_solve(
        cfg,
        laid,
        label="first mesh from the guess, every throttle free",
        progress=progress,
        guard_s=guard_s,
        max_iter=policy.GUESS_FREE_ITER,
        hand_on=True,
    )
    first = {"iterations": res.iterations, "wall_s": res.wall_s, "status": rec["status"]}
    if sol is None:
        msg = f"the first mesh from the guess: {res.status} after {res.iterations} iterations ({res.message})"
        return {"status": "failed", "message": msg, "passes": [], "multipliers": None, "first_solve": first}
    out = refine_from_neighbour(
        cfg,
        cfg,
        sol,
        tolerance,
        progress=progress,
        guard_s=max(1.0, guard_s - (time.perf_counter() - t0)),
        max_pieces=max_pieces,
        max_refinements=max_refinements,
        round_max_iter=policy.GUESS_ROUND_MAX_ITER,
    )
    if out["passes"]:  # the first pass holds the free solve's iterations and time too
        p = out["passes"][0]
        p["iterations"] += res.iterations
        p["wall_s"] += res.wall_s
        p["start"] = "guess"
    coarse = {"solution": out["walked"], "multipliers": None} if out.get("walked") is not None else None
    return {**out, "first_solve": first, "coarse": coarse}
