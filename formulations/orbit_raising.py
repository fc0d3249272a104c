"""Perigee-thrusting orbit raising as a Pyomo block (seed 000 Sec V, Eqs. 5-9).

One burn per orbit, centred at perigee; the decisions of orbit k are the thrust power
``p[k]`` (W, within the thruster's range) and the burn duration ``tau[k]`` (s). The
continuous-time problem is discretized into orbit-long intervals, as in the paper:

* mass: ``m[k] = m[k-1] - delta p[k] tau[k]`` (Eq. 4);
* perigee speed: ``v[k] = v[k-1] + c ln(m[k-1] / m[k])``, c = g0 Isp cos(err);
* apogee: Eq. 7 with the perigee fixed, written ``r_a (2 - nu) = r_p nu``,
  ``nu = r_p v^2 / mu`` (dimensionless: 1 circular, 2 parabolic);
* period of the coast after the burn: ``P = 2 pi sqrt(a^3 / mu)``;
* energy balance of that orbit (Eq. 8): ``p_s (P - t_e) >= p tau + p_n P``;
* battery pulse (Eq. 9): ``e_b[k] >= (p + p_n) tau`` with ``e_b[k]`` the store after k
  cycles (Eq. 11 fade): ``bus_cap[k] + n_units unit_cap[k]``;
* target: ``r_a[N] >= r_target``.

Eclipse times ``t_e[k]`` are mutable parameters: they depend on the orbit's shape and on
where the Sun is, and the study updates them from the solved trajectory and re-solves
(a fixed point; they move little between iterations). ``n_units`` is a variable, fixed
unless a sizing study frees it.

Expressions for objectives: ``T_escape`` (s; last burn time plus the coast to apogee),
``m_prop`` (kg), ``burn_time`` (s). Where only Eq. 8 binds, power and duration enter
through their product alone, so the split is not unique; objectives add
``BURN_TIE_BREAK * burn_time`` to prefer the shortest burns, which the idealization of
short burns centred at perigee assumes (it changes the time by under 0.01 %).
:func:`initialize` loads a forward simulation
(:func:`formulations.core.perigee.simulate_greedy`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pyomo.environ as pyo
from pyomo.environ import units as u

from formulations.core.orbits import circular_velocity
from formulations.core.perigee import PerigeeProblem


@dataclass(frozen=True)
class PerigeeBlockConfig:
    """Configuration of a perigee-thrusting block.

    Attributes:
        problem: the physical numbers.
        n_orbits: number of burns N (the study searches over it).
        t_e: eclipse time of the coast after each burn, s (length N).
        n_units_max: upper bound on extra storage units when ``n_units`` is freed.
    """

    problem: PerigeeProblem
    n_orbits: int
    t_e: tuple[float, ...]
    n_units_max: float = 400.0

    def __post_init__(self):
        if len(self.t_e) != self.n_orbits:
            raise ValueError(f"t_e has {len(self.t_e)} entries for {self.n_orbits} orbits")


BURN_TIE_BREAK = 1e-3
"""Weight of the total burn time added to objectives to pick the shortest burns, -."""

# Nominal magnitudes: the scaling factor of each quantity is 1 / nominal.
_NOMINAL = {
    "p": 100.0,
    "tau": 1e3,
    "m": 1.0,
    "v": 1e4,
    "r_a": 1e7,
    "P": 1e4,
    "n_units": 10.0,
    "mass": 1.0,
    "rocket": 1e4,
    "apogee": 1e7,
    "period": 1e4,
    "balance": 1e5,
    "pulse": 1e5,
    "target": 1e7,
    "T_escape": 1e7,
}


def build(b: pyo.Block, cfg: PerigeeBlockConfig) -> None:
    """Add the variables, parameters and constraints of perigee thrusting to block ``b``."""
    pr = cfg.problem
    N = cfg.n_orbits
    mu = pr.mu
    cycles = np.arange(1, N + 1)

    # ---------------------------------------------------------------- sets and data
    b.K = pyo.RangeSet(1, N, doc="burns (one per orbit)")
    b.K0 = pyo.RangeSet(0, N, doc="states: 0 initial, k after burn k")
    b.r_p = pyo.Param(initialize=pr.r_p, units=u.m, doc="perigee radius, m")
    b.mu = pyo.Param(initialize=mu, units=u.m**3 / u.s**2, doc="gravitational parameter, m^3/s^2")
    b.delta = pyo.Param(initialize=pr.delta, units=u.kg / u.J, doc="mass flow per power, kg/J (Eq. 4)")
    b.c = pyo.Param(initialize=pr.c, units=u.m / u.s, doc="useful exhaust velocity g0 Isp cos(err), m/s")
    b.p_s = pyo.Param(initialize=pr.p_solar, units=u.W, doc="solar power in sun, W")
    b.p_n = pyo.Param(initialize=pr.p_bus, units=u.W, doc="bus power, W")
    b.r_target = pyo.Param(initialize=pr.r_target, units=u.m, doc="apogee to reach, m")
    b.t_e = pyo.Param(
        b.K,
        initialize=dict(zip(range(1, N + 1), cfg.t_e)),
        mutable=True,
        units=u.s,
        doc="eclipse time of the coast after burn k, s",
    )
    b.bus_cap = pyo.Param(
        b.K,
        initialize=dict(zip(range(1, N + 1), pr.storage.bus_capacity(cycles))),
        mutable=True,
        units=u.J,
        doc="bus battery energy after k cycles, J (Eq. 11)",
    )
    b.unit_cap = pyo.Param(
        b.K,
        initialize=dict(zip(range(1, N + 1), pr.storage.unit_capacity(cycles))),
        mutable=True,
        units=u.J,
        doc="energy of one extra unit after k cycles, J (Eq. 11)",
    )

    # ---------------------------------------------------------------- decisions
    v0 = float(circular_velocity(pr.r_p, mu))
    v_esc = float(np.sqrt(2 * mu / pr.r_p))
    b.p = pyo.Var(b.K, bounds=(pr.p_min, pr.p_max), initialize=pr.p_max, units=u.W, doc="thrust power of burn k, W")
    b.tau = pyo.Var(b.K, bounds=(0.0, pr.tau_max), initialize=60.0, units=u.s, doc="duration of burn k, s")
    b.n_units = pyo.Var(
        bounds=(0.0, cfg.n_units_max),
        initialize=pr.storage.n_units,
        doc="extra storage units (fixed unless a sizing study frees it)",
    )
    b.n_units.fix(pr.storage.n_units)

    # ---------------------------------------------------------------- states
    b.m = pyo.Var(b.K0, bounds=(1e-3, pr.m0), initialize=pr.m0, units=u.kg, doc="mass after burn k, kg")
    b.v = pyo.Var(
        b.K0, bounds=(v0 * (1 - 1e-9), v_esc), initialize=v0, units=u.m / u.s, doc="perigee speed after burn k, m/s"
    )
    b.r_a = pyo.Var(
        b.K, bounds=(pr.r_p * (1 - 1e-9), None), initialize=pr.r_p, units=u.m, doc="apogee radius after burn k, m"
    )
    b.P = pyo.Var(b.K, bounds=(0.0, None), initialize=5.7e3, units=u.s, doc="period after burn k, s")
    b.m[0].fix(pr.m0)
    b.v[0].fix(v0)

    # ---------------------------------------------------------------- dynamics
    @b.Constraint(b.K, doc="propellant use (Eq. 4)")
    def mass(b, k):
        return b.m[k] == b.m[k - 1] - b.delta * b.p[k] * b.tau[k]

    @b.Constraint(b.K, doc="perigee speed gain, rocket equation")
    def rocket(b, k):
        return b.v[k] == b.v[k - 1] + b.c * pyo.log(b.m[k - 1] / b.m[k])

    @b.Constraint(b.K, doc="apogee after the burn (Eq. 7, perigee fixed)")
    def apogee(b, k):
        nu = b.r_p * b.v[k] ** 2 / b.mu
        return b.r_a[k] * (2 - nu) == b.r_p * nu

    @b.Constraint(b.K, doc="period of the coast after burn k")
    def period(b, k):
        return b.P[k] == 2 * np.pi * pyo.sqrt(((b.r_p + b.r_a[k]) / 2) ** 3 / b.mu)

    # ---------------------------------------------------------------- energy
    @b.Expression(b.K, doc="usable stored energy at cycle k, J (Eq. 11)")
    def e_b(b, k):
        return b.bus_cap[k] + b.n_units * b.unit_cap[k]

    @b.Constraint(b.K, doc="energy balance of the orbit after burn k (Eq. 8)")
    def balance(b, k):
        return b.p_s * (b.P[k] - b.t_e[k]) >= b.p[k] * b.tau[k] + b.p_n * b.P[k]

    @b.Constraint(b.K, doc="battery pulse: the burn does not deplete the store (Eq. 9)")
    def pulse(b, k):
        return b.e_b[k] >= (b.p[k] + b.p_n) * b.tau[k]

    # ---------------------------------------------------------------- objectives' terms
    b.m_prop = pyo.Expression(expr=b.m[0] - b.m[N], doc="propellant used, kg")
    b.burn_time = pyo.Expression(expr=sum(b.tau[k] for k in b.K), doc="total burn time, s")

    # ---------------------------------------------------------------- scaling
    b.scaling_factor = pyo.Suffix(direction=pyo.Suffix.EXPORT)
    b.objective_scale = 1.0 / _NOMINAL["T_escape"]  # for the objective the study attaches
    for name in ("p", "tau", "m", "v", "r_a", "P", "mass", "rocket", "apogee", "period", "balance", "pulse"):
        comp = getattr(b, name)
        for idx in comp:
            if not (comp.ctype is pyo.Var and comp[idx].fixed):  # fixed vars are not exported
                b.scaling_factor[comp[idx]] = 1.0 / _NOMINAL[name]
    set_horizon(b, N)  # adds the target constraint and T_escape for the last burn


def initialize(b: pyo.Block, cfg: PerigeeBlockConfig, sim: dict[str, np.ndarray]) -> None:
    """Load a forward simulation into the block, truncated or padded to N burns.

    Padding repeats the last state with a short burn so that the guess stays inside the
    bounds; the solver then redistributes the burns.
    """
    N = cfg.n_orbits
    n_sim = len(sim["tau"])
    for k in range(1, N + 1):
        j = min(k, n_sim) - 1
        b.p[k].set_value(float(np.clip(sim["p"][j], b.p[k].lb, b.p[k].ub)))
        b.tau[k].set_value(float(sim["tau"][j]) if k <= n_sim else 1.0)
        b.m[k].set_value(float(sim["m"][j]))
        b.v[k].set_value(float(sim["v_p"][j]))
        b.r_a[k].set_value(float(sim["r_a"][j]))
        b.P[k].set_value(float(sim["P"][j]))


def set_eclipses(b: pyo.Block, t_e) -> None:
    """Update the eclipse-time parameters (s), one per burn."""
    for k, te in zip(b.K, t_e):
        b.t_e[k] = float(te)


def solution(b: pyo.Block) -> dict[str, np.ndarray]:
    """Per-burn arrays of the solved block up to its horizon (same keys as the forward
    simulation)."""
    K = list(range(1, b.horizon + 1))
    P = np.array([pyo.value(b.P[k]) for k in K])
    t = np.concatenate([[0.0], np.cumsum(P[:-1])])
    t_e = np.array([pyo.value(b.t_e[k]) for k in K])
    return {
        "t": t,
        "p": np.array([pyo.value(b.p[k]) for k in K]),
        "tau": np.array([pyo.value(b.tau[k]) for k in K]),
        "m": np.array([pyo.value(b.m[k]) for k in K]),
        "v_p": np.array([pyo.value(b.v[k]) for k in K]),
        "r_a": np.array([pyo.value(b.r_a[k]) for k in K]),
        "P": P,
        "t_e": t_e,
        "t_s": P - t_e,
        "e_b": np.array([pyo.value(b.e_b[k]) for k in K]),
        "T": float(pyo.value(b.T_escape)),
    }


def set_horizon(b: pyo.Block, n: int) -> None:
    """Make burn ``n`` the last one: later burns are fixed to zero (coasts), the target
    constraint moves to ``r_a[n]`` and ``T_escape`` to the apogee after burn n.

    Lets one model built for N burns answer for any n <= N; an objective built on
    ``b.T_escape`` must be rebuilt after this call.
    """
    N = len(b.K)
    if not 1 <= n <= N:
        raise ValueError(f"horizon {n} outside 1..{N}")
    for k in b.K:
        for var, nominal, value in ((b.tau[k], _NOMINAL["tau"], 0.0), (b.p[k], _NOMINAL["p"], b.p[k].lb)):
            if k > n:
                var.fix(value)
                b.scaling_factor.pop(var, None)  # fixed variables are not exported
            else:
                var.unfix()
                b.scaling_factor[var] = 1.0 / nominal
    if hasattr(b, "target"):
        b.scaling_factor.pop(b.target, None)
    for name in ("target", "T_escape"):
        if hasattr(b, name):
            b.del_component(name)
    b.target = pyo.Constraint(expr=b.r_a[n] >= b.r_target, doc="apogee reaches the target")
    b.scaling_factor[b.target] = 1.0 / _NOMINAL["target"]
    b.T_escape = pyo.Expression(
        expr=sum(b.P[k] for k in range(1, n)) + b.P[n] / 2, doc="time from burn 1 to apogee after burn n, s (Eq. 13)"
    )
    b.horizon = n


def dose_expression(b: pyo.Block, surrogate, n: int | None = None):
    """Summed per-orbit dose of burns 1..n from a smooth surrogate, rad.

    ``surrogate`` has ``r_p``, ``centers``, ``width`` and ``coef`` (see
    :class:`formulations.core.radiation.DoseSurrogate`): the dose of the orbit after burn k
    is ``exp(sum_j c_j exp(-((ln(r_a/r_p) - x_j)/w)^2 / 2))``.
    """
    n = b.horizon if n is None else n

    def orbit(k):
        x = pyo.log(b.r_a[k] / b.r_p)
        return pyo.exp(
            sum(
                c * pyo.exp(-0.5 * ((x - xj) / surrogate.width) ** 2)
                for c, xj in zip(surrogate.coef, surrogate.centers)
            )
        )

    return sum(orbit(k) for k in range(1, n + 1))
