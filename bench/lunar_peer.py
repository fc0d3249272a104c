"""The lunar transfer's separated Hermite-Simpson NLP written directly in CasADi (issue 8,
comparison 3): the transcription of ``formulations/lunar_transfer.py``, variable for
variable and constraint for constraint, as an SX graph solved by CasADi's bundled IPOPT.

Same mesh, same initial point (the suite's sampled forward simulation), same options as
``sizing.studies.lunar.solve_collocation``. The dynamics come from the same plain
functions (``formulations.core.pbrfbp``), given CasADi's math, so the peer cannot drift
from the model it is compared with.
"""

from __future__ import annotations

import time

import numpy as np

from formulations.core import pbrfbp as P
from formulations.lunar_transfer import STATES, TransferConfig

CONTROLS = ("pi", "th")
DEFINED = ("w", "ax", "ay")
"""Auxiliary variables the suite's block defines by equalities (clock rate and gravity)."""


def _bounds(cfg: TransferConfig) -> dict[str, tuple[float, float]]:
    """The block's variable bounds (``lunar_transfer.build``)."""
    big = 10.0
    inf = np.inf
    return {"x": (-big, big), "y": (-big, big), "vx": (-big, big), "vy": (-big, big), "mr": (0.3, 1.0),
            "t": (0.0, cfg.tf_days[1] * 86400 / P.TU), "pi": (0.0, 1.0), "th": (-inf, inf),
            "w": (0.0, inf), "ax": (-inf, inf), "ay": (-inf, inf)}


def build(cfg: TransferConfig, guess: dict[str, np.ndarray]):
    """The NLP as CasADi symbols: ``(x, f, g, lbg, ubg, x0, lbx, ubx, unpack)``.

    ``guess`` is the suite's sampled guess (``lunar_guess.sample``): nodes and midpoints
    interleaved; the defined variables start at their defining values, as in
    ``lunar_transfer.initialize``.
    """
    import casadi as ca

    n = cfg.n_segments
    names = STATES + CONTROLS + DEFINED
    node = {k: ca.SX.sym(k, n + 1) for k in names}
    mid = {k: ca.SX.sym(k + "_c", n) for k in names}
    phi0, S = ca.SX.sym("phi0"), ca.SX.sym("S")
    g, lbg, ubg = [], [], []

    def con(expr, lo=0.0, hi=0.0):
        g.append(expr)
        lbg.append(np.full(expr.shape[0], lo))
        ubg.append(np.full(expr.shape[0], hi))

    def rhs(v):
        at = v["pi"] * cfg.a_max / v["mr"]
        w = v["w"]
        return (w * v["vx"], w * v["vy"], w * (v["ax"] + 2 * v["vy"] + at * ca.cos(v["th"])),
                w * (v["ay"] - 2 * v["vx"] + at * ca.sin(v["th"])), -w * v["pi"] * cfg.mdot, w)

    for v in (node, mid):
        ax, ay = P.accel_gravity(v["x"], v["y"], v["t"], phi0, sqrt=ca.sqrt, cos=ca.cos, sin=ca.sin)
        con(v["ax"] - ax)
        con(v["ay"] - ay)
        con(v["w"] - S / n * P.sundman_rate(v["x"], v["y"], cfg.c0, sqrt=ca.sqrt))   # w = dt/dsigma
    f_n, f_c = rhs(node), rhs(mid)
    for k, s in enumerate(STATES):   # Hermite-Simpson on a unit step in sigma
        z = node[s]
        con(mid[s] - (0.5 * (z[:-1] + z[1:]) + (f_n[k][:-1] - f_n[k][1:]) / 8))
        con(z[1:] - z[:-1] - (f_n[k][:-1] + 4 * f_c[k] + f_n[k][1:]) / 6)

    # Eqs. (5)-(9) of seed 002, as in lunar_transfer.build
    x0, y0, vx0, vy0 = node["x"][0], node["y"][0], node["vx"][0], node["vy"][0]
    r_geo = cfg.r_geo_m / P.DU
    v_geo = cfg.v_geo
    dv_max = (cfg.dv0_max_ms / P.VU) if cfg.dv0_max_ms is not None else 0.5 * v_geo
    con(node["t"][0])
    con(node["mr"][0] - 1)
    con((x0 + P.MU) ** 2 + y0**2 - r_geo**2)
    con((x0 + P.MU) * (vx0 - y0) + y0 * (vy0 + x0 + P.MU))
    dvx0 = vx0 - y0 + v_geo * y0 / r_geo
    dvy0 = vy0 + x0 + P.MU - v_geo * (x0 + P.MU) / r_geo
    con(dvx0**2 + dvy0**2, -np.inf, dv_max**2)
    con(dvx0 * (-y0) + dvy0 * (x0 + P.MU), 0.0, np.inf)
    xf, yf, vxf, vyf = node["x"][n], node["y"][n], node["vx"][n], node["vy"][n]
    dxf = xf - 1 + P.MU
    r2sq = dxf**2 + yf**2
    lo, hi = (cfg.r_target_m - cfg.band_m) / P.DU, (cfg.r_target_m + cfg.band_m) / P.DU
    con(r2sq, lo**2, hi**2)
    rf = ca.sqrt(r2sq)
    con((vxf - yf) * rf + ca.sqrt(P.MU / rf) * yf)
    con((vyf + dxf) * rf - ca.sqrt(P.MU / rf) * dxf)
    t_lo, t_hi = (d * 86400 / P.TU for d in cfg.tf_days)
    con(node["t"][n], t_lo, t_hi)

    x = ca.vertcat(*(node[k] for k in names), *(mid[k] for k in names), phi0, S)
    b = _bounds(cfg)
    start = _start(cfg, guess)
    lbx = np.concatenate([np.full(n + 1, b[k][0]) for k in names] + [np.full(n, b[k][0]) for k in names]
                         + [[-np.inf, 1.0]])
    ubx = np.concatenate([np.full(n + 1, b[k][1]) for k in names] + [np.full(n, b[k][1]) for k in names]
                         + [[np.inf, 1e5]])
    x0v = np.concatenate([start[k][0::2] for k in names] + [start[k][1::2] for k in names]
                         + [[float(guess["phi0"]), float(guess["S"])]])
    x0v = np.clip(x0v, lbx, ubx)
    cat = np.concatenate
    mr_final = (n + 1) * names.index("mr") + n    # index of mr at the last node
    return x, -x[mr_final], ca.vertcat(*g), cat(lbg), cat(ubg), x0v, lbx, ubx, mr_final


def _start(cfg: TransferConfig, guess: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Interleaved start values of every variable: the guess, clipped to the bounds, and the
    clock and gravity evaluated on it."""
    b = _bounds(cfg)
    out = {k: np.clip(np.asarray(guess[k], float), *b[k]) for k in STATES + CONTROLS}
    ax, ay = P.accel_gravity(out["x"], out["y"], out["t"], float(guess["phi0"]))
    w = float(guess["S"]) / cfg.n_segments * P.sundman_rate(out["x"], out["y"], cfg.c0)
    out.update({"ax": ax, "ay": ay, "w": w})
    return out


def solve(cfg: TransferConfig, guess: dict[str, np.ndarray], *, tol: float, max_iter: int,
          options: dict) -> dict:
    """Build and solve with CasADi's IPOPT; wall, build and IPOPT-internal times, iterations,
    m_f/m_0 and status."""
    import casadi as ca

    t0 = time.perf_counter()
    x, f, g, lbg, ubg, x0, lbx, ubx, i_mf = build(cfg, guess)
    solver = ca.nlpsol("lunar", "ipopt", {"x": x, "f": f, "g": g},
                       {"ipopt": {"tol": tol, "max_iter": max_iter, "print_level": 0, **options},
                        "print_time": False})
    build_s = time.perf_counter() - t0
    sol = solver(x0=x0, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
    wall = time.perf_counter() - t0
    st = solver.stats()
    # CasADi's split of the wall time: its own function evaluations (f, g, their derivatives
    # and the Hessian) against the rest, which is IPOPT (linear algebra and line search)
    evals = sum(v for k, v in st.items() if k.startswith("t_wall_nlp_"))
    return {"wall_s": wall, "build_s": build_s, "iterations": int(st["iter_count"]),
            "status": "optimal" if st["success"] else str(st["return_status"]),
            "mf_m0": float(np.asarray(sol["x"])[i_mf, 0]), "eval_s": evals,
            "ipopt_s": wall - build_s - evals, "version": ca.__version__,
            "n_x": int(x.shape[0]), "n_g": int(g.shape[0])}
