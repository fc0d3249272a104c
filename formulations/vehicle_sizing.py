"""Vehicle sizing with discrete choices as a Pyomo MINLP: constant-thrust escape spiral.

Seed 000 asks for the vehicle and how to fly it in one optimization. This block chooses,
together:

* discrete: the form factor ``yF[f]``, and one *combination* ``z[c]`` of storage
  technology, unit count, thruster and propellant (one-hot), from which the unit count
  ``n[s]`` (an integer), the technology ``yS[s]``, the thruster ``yT[t]`` and the
  thruster-propellant pair ``yK[k]`` follow;
* continuous: the constant thrust power, through the escape time it gives.

Physics (SI; Eqs. of seed 000):

* propellant by the rocket equation on the closed-form spiral dV (Eq. 1): for a
  combination the dry mass is fixed, so ``m_p`` is a constant of the combination;
* burn time: the propellant flows at ``delta p`` (Eq. 4), so ``p T = m_p / delta``;
* power: ``p_min <= p <= min(p_max, p_Eq8)`` where Eq. 8 with continuous thrust on the
  first orbit (the longest eclipse) gives ``p_s (P_0 - t_e0) >= (p + p_n) P_0``;
* eclipse load at end of life (Eq. 10) with the Eq. 11 fade after ``T / P_0`` cycles (an
  upper bound on the orbits flown): ``(p + p_n) t_e0 <= E(T)``;
* mass and volume of the chosen form factor: fixed components and thruster, the units,
  the propellant tank (volume from the storage density).

Why this form is exact for outer approximation. Eq. 11 is ``A e^{-B c} + C``; every fading
store shares the Li-ion ``B`` (the bus battery is the catalog's cell), so the fade state
``w = exp(-B T / P_0)`` makes the stored energy *linear*: ``E = a_c w + e0_c``. Multiplying
Eq. 10 by ``T = -(P_0/B) ln w`` gives ``m_p t_e0 / delta <= (P_0/B) psi_c(w)`` with
``psi_c(w) = -ln(w) (a_c w + b_c)``, ``b_c = e0_c - p_n t_e0``. ``psi_c'' = (b_c - a_c w)/w^2``:
concave, hence the constraint convex, wherever ``w >= b_c / a_c``. The power bounds are
bounds on ``w`` (``m_p`` is a constant of the combination) and the objective ``T`` is a
convex function of ``w``. With one ``w_c`` per combination (``w_c = 1`` when not chosen)
every nonlinear function is convex on its domain, so MindtPy's OA cuts never cut off a
design, and the OA optimum is the global one of this model. The domain ``w_c >= b_c/a_c``
is an escape time ``T <= (P_0/B) ln(a_c/b_c)`` (about 250 days for twelve ultracapacitors,
460 for twelve Li-ion cells): beyond it the energy floor ``e0_c`` alone carries the eclipse
and the set of feasible times splits in two; those slower designs are outside the model
(:func:`combinations` reports the bound; a test shows the default catalog loses no
optimum to it). Stores without fade (``battery_fade = false``, ultracapacitors with no bus
fade) are linear in ``T`` and use it directly.

:func:`build_direct` is the plain form (``T p delta = m_p``, fade in ``T``) for one fixed
combination: the NLP that enumeration solves, an independent check of this one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pyomo.environ as pyo
from pyomo.environ import units as u

from formulations.core.constants import DAY, G0
from formulations.core.energy import degradation_factor
from formulations.core.propulsion import margined_dv, margined_load, rocket_propellant

YEAR = 365.25 * DAY
U = u.L
"""A CubeSat unit (a 10 cm cube) is one litre: Pyomo's unit for the volumes in U."""
S_PER_YEAR = YEAR * u.s / u.year
"""Seconds per (Julian) year, as a Pyomo quantity: the time variables are in years."""


@dataclass(frozen=True)
class FormFactorOption:
    name: str
    volume_U: float  # usable volume, U
    mass_kg: float  # mass limit, kg


@dataclass(frozen=True)
class StorageOption:
    name: str
    unit_mass_kg: float
    unit_volume_U: float
    unit_energy_J: float
    max_dod: float
    fade: tuple[float, float, float] | None  # Eq. 11 (A, B, C) or None


@dataclass(frozen=True)
class PropellantOption:
    """One thruster with one propellant it has performance data for, and what it brings.

    Attributes:
        name: the propellant; thruster: the thruster.
        isp_s, delta_kg_per_J: its performance (Eq. 4: mdot = delta p).
        volume_U_per_kg: tank volume per kg of propellant, U.
        base_mass_kg / base_volume_U: the vehicle's fixed components with this thruster.
        p_min, p_max: the thruster's power range, W.
    """

    name: str
    isp_s: float
    delta_kg_per_J: float
    volume_U_per_kg: float
    thruster: str = ""
    base_mass_kg: float = 0.0
    base_volume_U: float = 0.0
    p_min: float = 0.0
    p_max: float = math.inf

    @property
    def label(self) -> str:
        return f"{self.thruster} {self.name}".strip()


@dataclass(frozen=True)
class SizingConfig:
    """Numbers of one sizing problem (all SI but volume in U).

    Attributes:
        bus_battery_J: bus battery energy, new; ``bus_fade`` its Eq. 11 constants.
        dv: spiral delta-v, m/s (Eq. 1 closed form).
        period0_s, t_e0_s: period and eclipse time of the first orbit, s.
        p_solar, p_bus: power collected in sun and bus load, W.
        n_max: most units of any storage type.
        t_max_s: longest escape considered, s (the scenario's bound, or a default).
        tangents: valid tangent cuts per combination given to the MILP masters up front.
        objective: ``min_time``, ``min_propellant``, ``min_cells`` (fewest storage units)
            or ``min_volume`` (storage plus propellant volume).
    """

    form_factors: tuple[FormFactorOption, ...]
    storages: tuple[StorageOption, ...]
    propellants: tuple[PropellantOption, ...]
    bus_battery_J: float
    bus_fade: tuple[float, float, float] | None
    dv: float
    period0_s: float
    t_e0_s: float
    p_solar: float
    p_bus: float
    n_max: int
    t_max_s: float = 5 * YEAR
    objective: str = "min_time"
    tangents: int = 8
    dv_margin: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """Delta-V margin: fraction of ``dv`` and least m/s (the larger applies), and an extra
    fraction on top; the propellant is loaded for the margined delta-V (margins.csv)."""
    residual: float = 0.0
    """Propellant residuals, a fraction of the need, loaded on top and never burned."""

    @property
    def dv_load(self) -> float:
        """The delta-V the propellant is loaded for, m/s."""
        return float(margined_dv(self.dv, *self.dv_margin))

    @property
    def p_eq8(self) -> float:
        """Largest constant thrust power Eq. 8 allows on the first orbit, W."""
        return self.p_solar * (self.period0_s - self.t_e0_s) / self.period0_s - self.p_bus

    def p_cap(self, k: PropellantOption) -> float:
        """Largest constant power with thruster option ``k``: its own and Eq. 8's, W."""
        return min(k.p_max, self.p_eq8)

    @property
    def fade_rate(self) -> float | None:
        """Eq. 11's B shared by every fading store, per cycle (None: nothing fades)."""
        rates = {abc[1] for abc in [self.bus_fade] + [s.fade for s in self.storages] if abc is not None}
        if len(rates) > 1:
            raise ValueError(
                f"fading stores with different Eq. 11 rates B {sorted(rates)}: the sizing "
                "block needs one fade state (see the module docstring)"
            )
        return rates.pop() if rates else None


OBJECTIVE_UNITS = {"min_time": "yr", "min_propellant": "kg", "min_cells": "unit", "min_volume": "U"}
"""The scenario objectives the MINLP minimizes, with the unit of its objective value (the
block measures time in years); ``min_storage_volume`` (U) is the block's own, for the
Pareto fronts."""
OBJECTIVES = tuple(OBJECTIVE_UNITS)


@dataclass(frozen=True)
class Combination:
    """One storage technology, unit count and propellant, and its constants (SI, volume U).

    Attributes:
        m_dry, m_p, mass: dry mass, propellant loaded (rocket equation on Eq. 1's dV, with
            the margins), wet mass, kg; ``m_burn`` the propellant the nominal flight burns.
        volume: vehicle volume with the tank, U; ``propulsion_volume`` the units' and tank's.
        a, e0: stored energy at end of life ``E = a w + e0``, J (``a`` the fading part).
        b: ``e0 - p_n t_e0``, J; k_eclipse: ``m_burn t_e0 / delta``, J s.
        t_lo, t_hi: the escape-time domain, s: fastest at the power cap, slowest at
            ``p_min``, the scenario bound, or the convexity bound ``t_convex``.
    """

    storage: str
    n: int
    propellant: str
    thruster: str
    m_dry: float
    m_p: float
    m_burn: float
    volume: float
    propulsion_volume: float
    storage_volume: float
    a: float
    e0: float
    b: float
    k_eclipse: float
    delta: float
    t_lo: float
    t_hi: float
    t_convex: float

    @property
    def mass(self) -> float:
        return self.m_dry + self.m_p

    @property
    def option(self) -> str:
        """Label of its thruster and propellant (:attr:`PropellantOption.label`)."""
        return f"{self.thruster} {self.propellant}".strip()

    @property
    def fades(self) -> bool:
        return self.a > 0

    @property
    def possible(self) -> bool:
        """Whether any escape time satisfies the power bounds inside the domain."""
        return self.t_lo <= self.t_hi


def combinations(cfg: SizingConfig) -> list[Combination]:
    """Every storage x unit count x propellant of the configuration, with its constants."""
    B = cfg.fade_rate
    out = []
    for s in cfg.storages:
        for j in range(cfg.n_max + 1):
            stores = [(cfg.bus_battery_J, cfg.bus_fade), (j * s.unit_energy_J * s.max_dod, s.fade)]
            # normalized Eq. 11: E (A w + C)/(A + C) for a fading store, E for the others
            a = sum(e * abc[0] / (abc[0] + abc[2]) for e, abc in stores if abc is not None)
            e0 = sum(e * abc[2] / (abc[0] + abc[2]) if abc is not None else e for e, abc in stores)
            b = e0 - cfg.p_bus * cfg.t_e0_s
            t_convex = math.inf
            if a > 0 and b > 0 and cfg.t_e0_s > 0:  # no eclipse, no Eq. 10 constraint
                t_convex = cfg.period0_s / B * math.log(a / b) if b < a else 0.0
            for k in cfg.propellants:
                m_dry = k.base_mass_kg + j * s.unit_mass_kg
                c_ex = G0 * k.isp_s
                m_p = float(margined_load(m_dry, cfg.dv_load, c_ex, cfg.residual))
                # the nominal flight burns the unmargined need from the margined wet mass
                m_burn = float(rocket_propellant(m_dry + m_p, cfg.dv, c_ex))
                energy = m_burn / k.delta_kg_per_J  # p T, J
                vol_p = j * s.unit_volume_U + m_p * k.volume_U_per_kg
                out.append(
                    Combination(
                        s.name,
                        j,
                        k.name,
                        k.thruster,
                        m_dry,
                        m_p,
                        m_burn,
                        k.base_volume_U + vol_p,
                        vol_p,
                        j * s.unit_volume_U,
                        a,
                        e0,
                        b,
                        energy * cfg.t_e0_s,
                        k.delta_kg_per_J,
                        t_lo=energy / cfg.p_cap(k),
                        t_hi=min(cfg.t_max_s, energy / k.p_min if k.p_min > 0 else math.inf, t_convex),
                        t_convex=t_convex,
                    )
                )
    return out


def fade(cycles, abc, exp=math.exp):
    """Capacity fraction after ``cycles`` (Eq. 11 of seed 000, normalized); 1 without fade."""
    return 1.0 if abc is None else degradation_factor(cycles, *abc, exp=exp)


def build(b: pyo.Block, cfg: SizingConfig, elastic: bool = False) -> None:
    """Add the sizing MINLP (convex in its continuous variables, see the module docstring).

    ``elastic`` adds slacks ``s_mass`` (kg), ``s_volume`` (U) and ``s_energy`` (fraction of
    the Eq. 10 requirement) to the budgets and the eclipse constraint and minimizes their
    relative sum instead: the least relaxation that admits a design.

    Variables: ``z[c]`` (binary, the chosen combination), ``yF[f]`` (binary), ``n[s]``
    (integer units, -), ``yS[s]``, ``yK[k]`` (binary, implied), ``w[c]`` (fade state
    exp(-B T/P_0), -, 1 unless chosen; fading combinations), ``T[c]`` (escape time in
    years, 0 unless chosen: years keep it O(1) for the solver).
    """
    combos = combinations(cfg)
    B = cfg.fade_rate
    F = [f.name for f in cfg.form_factors]
    ff = {f.name: f for f in cfg.form_factors}
    b.combos = combos
    b.F = pyo.Set(initialize=F)
    b.S = pyo.Set(initialize=[s.name for s in cfg.storages])
    b.K = pyo.Set(initialize=[k.label for k in cfg.propellants])
    b.TH = pyo.Set(initialize=list(dict.fromkeys(k.thruster for k in cfg.propellants)))
    b.C = pyo.Set(initialize=range(len(combos)))
    fading = [i for i, c in enumerate(combos) if c.fades]
    b.CF = pyo.Set(initialize=fading, within=b.C)
    b.CL = pyo.Set(initialize=[i for i in range(len(combos)) if i not in set(fading)], within=b.C)
    one = u.dimensionless
    b.z = pyo.Var(b.C, domain=pyo.Binary, initialize=0, units=one, doc="combination chosen")
    b.yF = pyo.Var(b.F, domain=pyo.Binary, initialize=0, units=one, doc="form factor chosen")
    b.yS = pyo.Var(b.S, domain=pyo.Binary, units=one, doc="storage technology chosen (implied by z)")
    b.yK = pyo.Var(b.K, domain=pyo.Binary, units=one, doc="thruster and propellant chosen (implied by z)")
    b.yT = pyo.Var(b.TH, domain=pyo.Binary, units=one, doc="thruster chosen (implied by z)")
    b.n = pyo.Var(b.S, domain=pyo.NonNegativeIntegers, bounds=(0, cfg.n_max), units=one, doc="storage units, -")
    for i, c in enumerate(combos):
        if not c.possible:
            b.z[i].fix(0)  # no escape time meets the power bounds in the domain
    b.one = pyo.Constraint(expr=sum(b.z[i] for i in b.C) == 1)
    b.one_F = pyo.Constraint(expr=sum(b.yF[f] for f in F) == 1)
    b.n_def = pyo.Constraint(
        b.S, rule=lambda _, s: b.n[s] == sum(c.n * b.z[i] for i, c in enumerate(combos) if c.storage == s)
    )
    b.yS_def = pyo.Constraint(
        b.S, rule=lambda _, s: b.yS[s] == sum(b.z[i] for i, c in enumerate(combos) if c.storage == s)
    )
    b.yK_def = pyo.Constraint(
        b.K, rule=lambda _, k: b.yK[k] == sum(b.z[i] for i, c in enumerate(combos) if c.option == k)
    )
    b.yT_def = pyo.Constraint(
        b.TH, rule=lambda _, t: b.yT[t] == sum(b.z[i] for i, c in enumerate(combos) if c.thruster == t)
    )

    def w_bounds(_, i):
        c = combos[i]
        return (math.exp(-B * c.t_hi / cfg.period0_s), 1.0) if c.possible else (None, 1.0)

    b.w = pyo.Var(b.CF, bounds=w_bounds, initialize=1.0, units=one, doc="fade state exp(-B T / P0), -")
    b.T = pyo.Var(
        b.C, bounds=(0, cfg.t_max_s / YEAR), initialize=0.0, units=u.year, doc="escape time, yr (0 unless chosen)"
    )
    for i in b.CF:
        if not combos[i].possible:
            b.w[i].fix(1.0)
    tau = cfg.period0_s / B / YEAR if B else None  # years per unit of -ln w
    if elastic:
        b.s_mass = pyo.Var(bounds=(0, None), initialize=0.0, units=u.kg, doc="mass relaxation, kg")
        b.s_volume = pyo.Var(bounds=(0, None), initialize=0.0, units=U, doc="volume relaxation, U")
        b.s_energy = pyo.Var(bounds=(0, 1), initialize=0.0, units=one, doc="eclipse-energy relaxation, -")
        s_m, s_v, s_e = b.s_mass, b.s_volume, b.s_energy
    else:
        s_m, s_v, s_e = 0.0 * u.kg, 0.0 * U, 0.0

    # fading: w = 1 when not chosen; the power cap is w <= exp(-B t_lo / P0) when chosen
    b.w_off = pyo.Constraint(b.CF, rule=lambda _, i: b.w[i] >= 1 - b.z[i])
    b.w_cap = pyo.Constraint(
        b.CF, rule=lambda _, i: b.w[i] <= 1 - b.z[i] * (1 - math.exp(-B * combos[i].t_lo / cfg.period0_s))
    )
    b.T_of_w = pyo.Constraint(b.CF, rule=lambda _, i: b.T[i] >= -tau * u.year * pyo.log(b.w[i]))

    def eclipse_fading(_, i):
        # Eq. 10 times T, divided by m_p t_e0 / delta: z <= (P0/B) psi(w) / k (O(1))
        c = combos[i]
        return b.z[i] - s_e <= -tau * YEAR / c.k_eclipse * pyo.log(b.w[i]) * (c.a * b.w[i] + c.b)

    # without an eclipse on the first orbit Eq. 10 asks nothing (k_eclipse = 0)
    b.CE = pyo.Set(initialize=[i for i in fading if combos[i].k_eclipse > 0], within=b.CF)
    b.eclipse = pyo.Constraint(b.CE, rule=eclipse_fading)

    # Valid inequalities: tangents of the two univariate functions at points spread evenly
    # in T over each domain (psi is concave there and -ln w convex, so every tangent bounds
    # the function from the safe side). They give the first MILP master the shape OA would
    # otherwise learn one NLP at a time; the nonlinear constraints stay, so nothing is lost.
    def tangents(i):
        c = combos[i]
        return [math.exp(-B * t / cfg.period0_s) for t in np.linspace(c.t_lo, c.t_hi, cfg.tangents)]

    cut_points = [(i, w0) for i in b.CF if combos[i].possible for w0 in tangents(i)] if cfg.tangents else []
    b.CUTS_E = pyo.Set(initialize=[q for q, (i, _) in enumerate(cut_points) if combos[i].k_eclipse > 0])
    b.CUTS = pyo.Set(initialize=range(len(cut_points)))

    def eclipse_cut(_, q):
        i, w0 = cut_points[q]
        c = combos[i]
        g0 = -math.log(w0) * (c.a * w0 + c.b)
        dg = -(c.a * w0 + c.b) / w0 - c.a * math.log(w0)
        return b.z[i] - s_e <= tau * YEAR / c.k_eclipse * (g0 + dg * (b.w[i] - w0))

    b.eclipse_cuts = pyo.Constraint(b.CUTS_E, rule=eclipse_cut)
    b.time_cuts = pyo.Constraint(
        b.CUTS,
        rule=lambda _, q: (
            b.T[cut_points[q][0]]
            >= -tau
            * u.year
            * (math.log(cut_points[q][1]) + (b.w[cut_points[q][0]] - cut_points[q][1]) / cut_points[q][1])
        ),
    )

    # no fade: everything is linear in T
    b.T_lo = pyo.Constraint(b.CL, rule=lambda _, i: b.T[i] >= combos[i].t_lo / YEAR * u.year * b.z[i])
    b.T_hi = pyo.Constraint(b.CL, rule=lambda _, i: b.T[i] <= combos[i].t_hi / YEAR * u.year * b.z[i])
    b.CLE = pyo.Set(initialize=[i for i in b.CL if combos[i].k_eclipse > 0], within=b.CL)
    b.eclipse_linear = pyo.Constraint(
        b.CLE, rule=lambda _, i: combos[i].k_eclipse / YEAR * (b.z[i] - s_e) <= combos[i].b * b.T[i] / u.year
    )

    def pick(attr):
        return sum(getattr(c, attr) * b.z[i] for i, c in enumerate(combos))

    b.time = pyo.Expression(expr=sum(b.T[i] for i in b.C), doc="escape time, yr")
    b.m_p = pyo.Expression(expr=pick("m_p") * u.kg, doc="propellant, kg")
    b.mass = pyo.Expression(expr=pick("mass") * u.kg, doc="wet mass, kg")
    b.volume = pyo.Expression(expr=pick("volume") * U, doc="volume, U")
    b.mass_limit = pyo.Expression(expr=sum(b.yF[f] * ff[f].mass_kg for f in F) * u.kg, doc="mass limit, kg")
    b.volume_limit = pyo.Expression(expr=sum(b.yF[f] * ff[f].volume_U for f in F) * U, doc="usable volume, U")
    b.mass_budget = pyo.Constraint(expr=b.mass <= b.mass_limit + s_m)
    b.volume_budget = pyo.Constraint(expr=b.volume <= b.volume_limit + s_v)
    if elastic:
        m_ref = max(f.mass_kg for f in cfg.form_factors)
        v_ref = max(f.volume_U for f in cfg.form_factors)
        b.obj = pyo.Objective(expr=s_m / (m_ref * u.kg) + s_v / (v_ref * U) + s_e)
    else:
        b.obj = pyo.Objective(expr=objective_expression(b, cfg.objective, pick))
    initialize(b, cfg)


def objective_expression(b, kind: str, pick):
    """The scenario's objective on the block (units: yr, kg, units, U)."""
    if kind not in OBJECTIVES + ("min_storage_volume",):
        raise ValueError(f"objective {kind!r} is not one of the sizing objectives {OBJECTIVES}")
    return {
        "min_time": lambda: b.time,
        "min_propellant": lambda: b.m_p,
        "min_cells": lambda: pick("n"),
        "min_volume": lambda: pick("propulsion_volume"),
        "min_storage_volume": lambda: pick("storage_volume"),
    }[kind]()


def initialize(b: pyo.Block, cfg: SizingConfig) -> None:
    """A consistent point by forward evaluation: the lightest possible combination, the
    first form factor, flown at the power cap (the fastest the power bounds allow)."""
    combos = b.combos
    possible = [i for i, c in enumerate(combos) if c.possible]
    if not possible:
        return
    i0 = min(possible, key=lambda i: combos[i].mass)
    B = cfg.fade_rate
    for i in b.C:
        if not b.z[i].fixed:
            b.z[i].set_value(1 if i == i0 else 0)
        b.T[i].set_value(combos[i].t_lo / YEAR if i == i0 else 0.0)
        if i in b.CF and not b.w[i].fixed:
            b.w[i].set_value(math.exp(-B * combos[i].t_lo / cfg.period0_s) if i == i0 else 1.0)
    for j, f in enumerate(b.F):
        b.yF[f].set_value(1 if j == 0 else 0)
    for s in b.S:
        b.yS[s].set_value(1 if s == combos[i0].storage else 0)
        b.n[s].set_value(combos[i0].n if s == combos[i0].storage else 0)
    for k in b.K:
        b.yK[k].set_value(1 if k == combos[i0].option else 0)
    for t in b.TH:
        b.yT[t].set_value(1 if t == combos[i0].thruster else 0)


def chosen(b: pyo.Block, cfg: SizingConfig) -> dict:
    """The design of a solved :func:`build` block (see :func:`design_of`)."""
    i = max(b.C, key=lambda i: pyo.value(b.z[i]))
    c = b.combos[i]
    f = next(f for f in cfg.form_factors if f.name == max(b.F, key=lambda f: pyo.value(b.yF[f])))
    # IPOPT may leave a variable past a bound by its tolerance (bound_relax_factor): project
    # back, so that the power never exceeds the cap the orbit-by-orbit check applies exactly
    if c.fades:
        w = min(pyo.value(b.w[i]), math.exp(-cfg.fade_rate * c.t_lo / cfg.period0_s))
        t = -math.log(w) * cfg.period0_s / cfg.fade_rate
    else:
        t = max(pyo.value(b.T[i]) * YEAR, c.t_lo)
    return design_of(c, f, t, cfg)


def design_of(c: Combination, f: FormFactorOption, t: float, cfg: SizingConfig) -> dict:
    """Choices and continuous decisions of one design flown for ``t`` s: power
    ``m_p / (delta T)`` (Eq. 4), end-of-life storage against the eclipse load (Eq. 10)."""
    p = c.m_burn / (c.delta * t)
    st = next(s for s in cfg.storages if s.name == c.storage)
    cycles = t / cfg.period0_s
    e_eol = cfg.bus_battery_J * fade(cycles, cfg.bus_fade) + c.n * st.unit_energy_J * st.max_dod * fade(cycles, st.fade)
    d = {
        "form_factor": f.name,
        "storage": c.storage,
        "n_storage_units": c.n,
        "propellant": c.propellant,
        "thruster": c.thruster,
        "power_W": p,
        "propellant_kg": c.m_p,
        "escape_days": t / DAY,
        "cycles": cycles,
        "mass_kg": c.mass,
        "mass_limit_kg": f.mass_kg,
        "volume_U": c.volume,
        "volume_limit_U": f.volume_U,
        "propulsion_volume_U": c.propulsion_volume,
        "dry_mass_kg": c.m_dry,
        "storage_eol_J": e_eol,
        "eclipse_load_J": (p + cfg.p_bus) * cfg.t_e0_s,
        "storage_volume_U": c.storage_volume,
    }
    d["objective"] = objective_value(cfg.objective, d)
    return d


def objective_value(objective: str, d: dict, dose_krad: float | None = None) -> float | None:
    """The value ``objective`` ranks designs by, from a design document (:func:`design_of`'s
    keys): years, kg, units, U, or krad for ``min_dose`` (given separately: only a flown
    trajectory has a dose)."""
    return {
        "min_time": lambda: d["escape_days"] * DAY / YEAR,
        "min_propellant": lambda: d["propellant_kg"],
        "min_cells": lambda: d["n_storage_units"],
        "min_volume": lambda: d["propulsion_volume_U"],
        "min_storage_volume": lambda: d["storage_volume_U"],
        "min_dose": lambda: dose_krad,
    }[objective]()


def build_direct(b: pyo.Block, cfg: SizingConfig, fixed: dict, convex_domain: bool = True) -> None:
    """The plain NLP of one fixed combination ``{"form_factor", "storage", "propellant",
    "n", "thruster"}`` (``thruster`` may be left out when the configuration has one): power
    ``p`` (W) and time ``T`` (s) with ``T p delta = m_p`` and the Eq. 11 fade
    in ``T / P_0`` cycles. ``convex_domain`` bounds ``T`` by the combination's domain of
    :func:`build`; without it only by ``t_max_s``.

    An independent formulation of the same design problem, for enumeration and checks.
    """
    c = next(
        c
        for c in combinations(cfg)
        if (c.storage, c.n, c.propellant) == (fixed["storage"], fixed["n"], fixed["propellant"])
        and c.thruster == fixed.get("thruster", c.thruster)
    )
    k = next(k for k in cfg.propellants if k.label == c.option)
    f = next(f for f in cfg.form_factors if f.name == fixed["form_factor"])
    st = next(s for s in cfg.storages if s.name == c.storage)
    t_hi = min(cfg.t_max_s, c.t_convex) if convex_domain else cfg.t_max_s
    b.combo, b.form_factor = c, f
    b.p = pyo.Var(bounds=(k.p_min, k.p_max), initialize=cfg.p_cap(k), units=u.W, doc="thrust power, W")
    b.T = pyo.Var(bounds=(0, t_hi / YEAR), initialize=min(c.t_lo, t_hi) / YEAR, units=u.year, doc="escape time, yr")
    # Eq. 4, normalized: T p delta / m_p = 1
    b.burn = pyo.Constraint(expr=b.T * S_PER_YEAR * b.p * (c.delta * u.kg / u.J) / (c.m_burn * u.kg) == 1)
    p_bus = cfg.p_bus * u.W
    b.eq8 = pyo.Constraint(
        expr=cfg.p_solar * u.W * (cfg.period0_s - cfg.t_e0_s) * u.s >= (b.p + p_bus) * cfg.period0_s * u.s
    )
    cycles = b.T * S_PER_YEAR / (cfg.period0_s * u.s)
    e_eol = cfg.bus_battery_J * fade(cycles, cfg.bus_fade, exp=pyo.exp) + c.n * st.unit_energy_J * st.max_dod * fade(
        cycles, st.fade, exp=pyo.exp
    )
    # both sides in J, scaled by 1e-3 so that the row is O(1) for IPOPT
    b.eclipse = pyo.Constraint(expr=e_eol * u.J / 1e3 >= (b.p + p_bus) * cfg.t_e0_s * u.s / 1e3)
    # min_time is the only objective that depends on the flight; for the others the
    # combination fixes the value and the NLP is a feasibility problem (solved fastest first)
    b.obj = pyo.Objective(expr=b.T)


def direct_design(b: pyo.Block, cfg: SizingConfig) -> dict:
    """The design of a solved :func:`build_direct` block."""
    return design_of(b.combo, b.form_factor, pyo.value(b.T) * YEAR, cfg)
