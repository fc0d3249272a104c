"""The perigee-thrusting NLP written the ways an engineer might instead of this suite:
CasADi's Opti stack with IPOPT, and SciPy's SLSQP (the closest thing to the paper's
fmincon). Same problem, same scaling, same initial point as the suite's Pyomo block.

The problem is the suite's final one for the 28-cell scenario: the number of burns and
the eclipse times the suite's solve settled on (so every solver sees one fixed NLP), the
forward simulation as the initial point, objective (T_escape + 1e-3 burn time) / 1e7.
Variables per burn: p, tau, m, v, r_a, P (``formulations/orbit_raising.py``), each scaled
by the same nominal; constraints divided by the same nominals.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

NOM = {"p": 100.0, "tau": 1e3, "m": 1.0, "v": 1e4, "r_a": 1e7, "P": 1e4}
CNOM = {"mass": 1.0, "rocket": 1e4, "apogee": 1e7, "period": 1e4, "balance": 1e5, "pulse": 1e5, "target": 1e7}
TIE = 1e-3
OBJ_SCALE = 1e-7
IPOPT_OPTIONS = {"tol": 1e-8, "max_iter": 3000, "mu_strategy": "adaptive"}


@dataclass
class PeerRun:
    name: str
    wall_s: float
    iterations: int
    objective: float  # T_escape + 1e-3 burn time, s
    status: str
    build_s: float = 0.0
    note: str = ""


def problem_data(prob, t_e, greedy, n):
    """Plain numbers of the fixed NLP: bounds, eclipse times, capacities, initial point."""
    from formulations.core.orbits import circular_velocity

    k = np.arange(1, n + 1)
    e_b = prob.storage.bus_capacity(k) + prob.storage.n_units * prob.storage.unit_capacity(k)
    j = np.minimum(k, len(greedy["tau"])) - 1
    x0 = {
        "p": np.clip(greedy["p"][j], prob.p_min, prob.p_max),
        "tau": np.where(k <= len(greedy["tau"]), greedy["tau"][j], 1.0),
        "m": greedy["m"][j],
        "v": greedy["v_p"][j],
        "r_a": greedy["r_a"][j],
        "P": greedy["P"][j],
    }
    v0 = float(circular_velocity(prob.r_p, prob.mu))
    lb = {"p": prob.p_min, "tau": 0.0, "m": 1e-3, "v": v0 * (1 - 1e-9), "r_a": prob.r_p * (1 - 1e-9), "P": 0.0}
    ub = {
        "p": prob.p_max,
        "tau": prob.tau_max,
        "m": prob.m0,
        "v": float(np.sqrt(2 * prob.mu / prob.r_p)),
        "r_a": np.inf,
        "P": np.inf,
    }
    return {
        "n": n,
        "t_e": np.asarray(t_e, float),
        "e_b": e_b,
        "x0": x0,
        "lb": lb,
        "ub": ub,
        "v0": v0,
        "m0": prob.m0,
        "r_p": prob.r_p,
        "mu": prob.mu,
        "delta": prob.delta,
        "c": prob.c,
        "p_s": prob.p_solar,
        "p_n": prob.p_bus,
        "r_target": prob.r_target,
    }


def _casadi_nlp(d):
    """The NLP as CasADi symbols: (x, f, g, lbg, ubg, x0, lbx, ubx) in scaled units."""
    import casadi as ca

    n = d["n"]
    names = ("p", "tau", "m", "v", "r_a", "P")
    xs = {k: ca.SX.sym(k, n) for k in names}
    X = {k: xs[k] * NOM[k] for k in names}
    m_prev = ca.vertcat(d["m0"], X["m"][:-1])
    v_prev = ca.vertcat(d["v0"], X["v"][:-1])
    nu = d["r_p"] * X["v"] ** 2 / d["mu"]
    g, lbg, ubg = [], [], []

    def eq(expr, key):
        g.append(expr / CNOM[key])
        lbg.append(np.zeros(expr.shape[0]))
        ubg.append(np.zeros(expr.shape[0]))

    def geq(expr, key):  # expr >= 0
        g.append(expr / CNOM[key])
        lbg.append(np.zeros(expr.shape[0]))
        ubg.append(np.full(expr.shape[0], np.inf))

    eq(X["m"] - (m_prev - d["delta"] * X["p"] * X["tau"]), "mass")
    eq(X["v"] - (v_prev + d["c"] * ca.log(m_prev / X["m"])), "rocket")
    eq(X["r_a"] * (2 - nu) - d["r_p"] * nu, "apogee")
    eq(X["P"] - 2 * np.pi * ca.sqrt(((d["r_p"] + X["r_a"]) / 2) ** 3 / d["mu"]), "period")
    geq(d["p_s"] * (X["P"] - d["t_e"]) - X["p"] * X["tau"] - d["p_n"] * X["P"], "balance")
    geq(d["e_b"] - (X["p"] + d["p_n"]) * X["tau"], "pulse")
    geq(X["r_a"][-1:] - d["r_target"], "target")
    T = ca.sum1(X["P"][:-1]) + X["P"][-1] / 2
    f = (T + TIE * ca.sum1(X["tau"])) * OBJ_SCALE
    x = ca.vertcat(*(xs[k] for k in names))
    cat = np.concatenate
    return (
        x,
        f,
        ca.vertcat(*g),
        cat(lbg),
        cat(ubg),
        cat([np.asarray(d["x0"][k], float) / NOM[k] for k in names]),
        cat([np.full(n, d["lb"][k] / NOM[k]) for k in names]),
        cat([np.full(n, d["ub"][k] / NOM[k]) for k in names]),
    )


def solve_casadi(d) -> PeerRun:
    """CasADi (SX graph, exact Hessian) with its bundled IPOPT."""
    import casadi as ca

    t0 = time.perf_counter()
    x, f, g, lbg, ubg, x0, lbx, ubx = _casadi_nlp(d)
    solver = ca.nlpsol(
        "perigee",
        "ipopt",
        {"x": x, "f": f, "g": g},
        {"ipopt": {**IPOPT_OPTIONS, "print_level": 0}, "print_time": False},
    )
    build = time.perf_counter() - t0
    sol = solver(x0=x0, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
    wall = time.perf_counter() - t0
    st = solver.stats()
    return PeerRun(
        "CasADi + IPOPT",
        wall,
        int(st["iter_count"]),
        float(sol["f"]) / OBJ_SCALE,
        "optimal" if st["success"] else st["return_status"],
        build,
        f"CasADi {ca.__version__}, IPOPT bundled with CasADi",
    )


def _slsqp_child(d, queue):
    """SLSQP in its own process; reports every iteration to ``queue``."""
    import casadi as ca
    from scipy.optimize import minimize

    x, f, g, lbg, ubg, x0, lbx, ubx = _casadi_nlp(d)
    F = ca.Function("f", [x], [f, ca.gradient(f, x)])
    G = ca.Function("g", [x], [g, ca.jacobian(g, x)])
    eq = lbg == ubg

    def viol(z):
        gz = np.asarray(G(z)[0]).ravel()
        return float(max(np.max(np.abs(gz[eq])), np.max(np.maximum(lbg[~eq] - gz[~eq], 0.0)), 0.0))

    cons = [
        {
            "type": "eq",
            "fun": lambda z: np.asarray(G(z)[0]).ravel()[eq],
            "jac": lambda z: np.asarray(ca.densify(G(z)[1]))[eq],
        },
        {
            "type": "ineq",
            "fun": lambda z: np.asarray(G(z)[0]).ravel()[~eq],
            "jac": lambda z: np.asarray(ca.densify(G(z)[1]))[~eq],
        },
    ]
    state = {"it": 0}
    queue.put(("start", 0, float(F(x0)[0]) / OBJ_SCALE, viol(x0)))

    def callback(z):
        state["it"] += 1
        queue.put(("iter", state["it"], float(F(z)[0]) / OBJ_SCALE, viol(z)))

    bounds = list(zip(lbx, np.where(np.isinf(ubx), None, ubx)))
    res = minimize(
        lambda z: float(F(z)[0]),
        x0,
        jac=lambda z: np.asarray(F(z)[1]).ravel(),
        method="SLSQP",
        bounds=bounds,
        constraints=cons,
        callback=callback,
        options={"maxiter": 1000, "ftol": 1e-10},
    )
    queue.put(("done" if res.success else str(res.message), state["it"], float(res.fun) / OBJ_SCALE, viol(res.x)))


def solve_slsqp(d, time_limit_s: float = 300.0) -> PeerRun:
    """SciPy SLSQP from the same point, with exact gradients and Jacobians from CasADi
    (dense, as SLSQP needs them), in a child process stopped at ``time_limit_s`` (one
    SLSQP iteration on this problem can take minutes: the callback alone cannot stop it).
    A stopped run reports its last iterate; the ratio is then a lower bound."""
    import multiprocessing as mp

    ctx = mp.get_context("spawn")
    queue = ctx.Queue()
    t0 = time.perf_counter()
    proc = ctx.Process(target=_slsqp_child, args=(d, queue), daemon=True)
    proc.start()
    last = None
    while time.perf_counter() - t0 < time_limit_s:
        try:
            last = queue.get(timeout=1.0)
        except Exception:
            if not proc.is_alive():
                break
            continue
        if last[0] not in ("start", "iter"):
            break
    wall = time.perf_counter() - t0
    finished = last is not None and last[0] not in ("start", "iter")
    if proc.is_alive():
        proc.terminate()
    proc.join(5)
    if last is None:
        return PeerRun("SciPy SLSQP", wall, 0, float("nan"), f"no iterate within {time_limit_s:.0f} s")
    kind, its, obj, viol = last
    status = ("optimal" if kind == "done" else kind) if finished else f"stopped at the {time_limit_s:.0f} s limit"
    return PeerRun(
        "SciPy SLSQP",
        wall,
        its,
        obj,
        status,
        0.0,
        f"{its} iterations completed; max scaled constraint violation of the last iterate {viol:.2e}",
    )
