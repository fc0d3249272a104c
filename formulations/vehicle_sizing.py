"""Vehicle sizing with discrete choices as a Pyomo MINLP: constant-thrust escape spiral.

Seed 000 asks for the vehicle and how to fly it in one optimization. This block (first
part of that model) chooses, together:

* discrete: the form factor ``yF[f]``, the storage technology ``yS[s]`` with its unit count
  ``n[s]`` (integer, zero unless chosen), the propellant ``yK[k]``;
* continuous: the constant thrust power ``p`` (W), the propellant ``m_p`` (kg) and the
  escape time ``T`` (s).

Constraints (SI):

* propellant by the rocket equation on the closed-form spiral dV (Eq. 1 of seed 000):
  ``m_p = (e^{dV/c_k} - 1) m_dry`` for the chosen propellant k, written disaggregated
  (``m_dry = sum_k md[k]``, ``md[k] <= M yK[k]``, ``mp[k] = g_k md[k]``) so it stays linear;
* time: ``T delta_k p_k = mp[k]`` (Eq. 4: the propellant flows at ``delta p``), with the
  power disaggregated the same way;
* energy balance of the first orbit, which has the longest eclipse (Eq. 8 with continuous
  thrust): ``p_s (P_0 - t_e0) >= (p + p_n) P_0``;
* eclipse load at end of life (Eq. 10): the bus battery and the chosen units, Li-ion faded
  by Eq. 11 after ``T / P_0`` cycles (an upper bound on the orbits flown), cover
  ``(p + p_n) t_e0`` at the allowed depth of discharge;
* mass and volume of the chosen form factor: fixed components and thruster, the units, the
  propellant tank (volume from the storage density).

Objectives: ``T`` (min_time) or ``m_p`` (min_propellant). The products of binaries and
continuous variables are disaggregated; ``T p_k`` and the fade term stay nonconvex, so OA is
a heuristic here and :func:`enumerate_designs` certifies it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import pyomo.environ as pyo

from formulations.core.constants import G0
from formulations.core.energy import degradation_factor


@dataclass(frozen=True)
class FormFactorOption:
    name: str
    volume_U: float      # usable volume, U
    mass_kg: float       # mass limit, kg


@dataclass(frozen=True)
class StorageOption:
    name: str
    unit_mass_kg: float
    unit_volume_U: float
    unit_energy_J: float
    max_dod: float
    fade: tuple[float, float, float] | None   # Eq. 11 (A, B, C) or None


@dataclass(frozen=True)
class PropellantOption:
    name: str
    isp_s: float
    delta_kg_per_J: float
    volume_U_per_kg: float

    def per_dry_kg(self, dv: float) -> float:
        """Propellant per kg of dry mass for ``dv`` (m/s): e^{dV / (g0 Isp)} - 1 (rocket equation)."""
        return math.exp(dv / (G0 * self.isp_s)) - 1


@dataclass(frozen=True)
class SizingConfig:
    """Numbers of one sizing problem (all SI but volume in U).

    Attributes:
        base_mass_kg / base_volume_U: fixed components and the thruster.
        bus_battery_J: bus battery energy, new; ``bus_fade`` its Eq. 11 constants.
        dv: spiral delta-v, m/s (Eq. 1 closed form).
        period0_s, t_e0_s: period and eclipse time of the first orbit, s.
        p_solar, p_bus: power collected in sun and bus load, W.
        p_min, p_max: thruster power range, W.
        n_max: most units of any storage type.
        objective: ``min_time`` or ``min_propellant``.
    """

    form_factors: tuple[FormFactorOption, ...]
    storages: tuple[StorageOption, ...]
    propellants: tuple[PropellantOption, ...]
    base_mass_kg: float
    base_volume_U: float
    bus_battery_J: float
    bus_fade: tuple[float, float, float] | None
    dv: float
    period0_s: float
    t_e0_s: float
    p_solar: float
    p_bus: float
    p_min: float
    p_max: float
    n_max: int
    objective: str = "min_time"


def fade(cycles, abc, exp=math.exp):
    """Capacity fraction after ``cycles`` (Eq. 11 of seed 000, normalized); 1 without fade."""
    return 1.0 if abc is None else degradation_factor(cycles, *abc, exp=exp)


def build(b: pyo.Block, cfg: SizingConfig, fixed: dict | None = None) -> None:
    """Add the sizing MINLP to ``b``; ``fixed`` pins choices ``{"form_factor", "storage",
    "propellant", "n"}`` (by name, and the unit count) for enumeration."""
    F = [f.name for f in cfg.form_factors]
    S = [s.name for s in cfg.storages]
    K = [k.name for k in cfg.propellants]
    ff = {f.name: f for f in cfg.form_factors}
    st = {s.name: s for s in cfg.storages}
    pr = {k.name: k for k in cfg.propellants}
    b.F, b.S, b.K = pyo.Set(initialize=F), pyo.Set(initialize=S), pyo.Set(initialize=K)
    b.yF = pyo.Var(b.F, domain=pyo.Binary, doc="form factor chosen")
    b.yS = pyo.Var(b.S, domain=pyo.Binary, doc="storage technology chosen")
    b.yK = pyo.Var(b.K, domain=pyo.Binary, doc="propellant chosen")
    b.n = pyo.Var(b.S, domain=pyo.NonNegativeIntegers, bounds=(0, cfg.n_max), doc="storage units, -")
    m_cap = max(f.mass_kg for f in cfg.form_factors)
    b.md = pyo.Var(b.K, bounds=(0, m_cap), doc="dry mass, disaggregated by propellant, kg")
    b.mp = pyo.Var(b.K, bounds=(0, m_cap), doc="propellant, disaggregated, kg")
    b.pk = pyo.Var(b.K, bounds=(0, cfg.p_max), doc="thrust power, disaggregated, W")
    t_hi = 50 * 365.25 * 86400.0
    b.T = pyo.Var(bounds=(0, t_hi), initialize=1e7, doc="escape time, s")
    # scaled copy for the solver: T in years is O(1)
    b.T_yr = pyo.Expression(expr=b.T / (365.25 * 86400.0))
    b.one_F = pyo.Constraint(expr=sum(b.yF[f] for f in F) == 1)
    b.one_S = pyo.Constraint(expr=sum(b.yS[s] for s in S) == 1)
    b.one_K = pyo.Constraint(expr=sum(b.yK[k] for k in K) == 1)
    b.n_only_chosen = pyo.Constraint(b.S, rule=lambda _, s: b.n[s] <= cfg.n_max * b.yS[s])
    b.md_on = pyo.Constraint(b.K, rule=lambda _, k: b.md[k] <= m_cap * b.yK[k])
    b.pk_on = pyo.Constraint(b.K, rule=lambda _, k: b.pk[k] <= cfg.p_max * b.yK[k])
    b.pk_lo = pyo.Constraint(b.K, rule=lambda _, k: b.pk[k] >= cfg.p_min * b.yK[k])
    b.m_dry = pyo.Expression(expr=cfg.base_mass_kg + sum(b.n[s] * st[s].unit_mass_kg for s in S))
    b.dry_split = pyo.Constraint(expr=sum(b.md[k] for k in K) == b.m_dry)
    b.rocket = pyo.Constraint(b.K, rule=lambda _, k: b.mp[k] == pr[k].per_dry_kg(cfg.dv) * b.md[k])
    b.p = pyo.Expression(expr=sum(b.pk[k] for k in K), doc="thrust power, W")
    b.m_p = pyo.Expression(expr=sum(b.mp[k] for k in K), doc="propellant, kg")
    # T p delta = m_p for the chosen propellant, in kg (T in years for scaling)
    year = 365.25 * 86400.0
    b.burn = pyo.Constraint(b.K, rule=lambda _, k: b.T_yr * b.pk[k] * (pr[k].delta_kg_per_J * year) == b.mp[k])
    b.eq8 = pyo.Constraint(expr=cfg.p_solar * (cfg.period0_s - cfg.t_e0_s) >= (b.p + cfg.p_bus) * cfg.period0_s)
    cycles = b.T / cfg.period0_s

    def stored(s):
        o = st[s]
        return b.n[s] * o.unit_energy_J * o.max_dod * fade(cycles, o.fade, exp=pyo.exp)
    b.e_eol = pyo.Expression(expr=cfg.bus_battery_J * fade(cycles, cfg.bus_fade, exp=pyo.exp)
                             + sum(stored(s) for s in S), doc="end-of-life stored energy, J")
    # in kJ for scaling
    b.eclipse_load = pyo.Constraint(expr=b.e_eol / 1e3 >= (b.p + cfg.p_bus) * cfg.t_e0_s / 1e3)
    b.mass_limit = pyo.Expression(expr=sum(b.yF[f] * ff[f].mass_kg for f in F))
    b.volume_limit = pyo.Expression(expr=sum(b.yF[f] * ff[f].volume_U for f in F))
    b.mass = pyo.Expression(expr=b.m_dry + b.m_p, doc="wet mass, kg")
    b.volume = pyo.Expression(expr=cfg.base_volume_U + sum(b.n[s] * st[s].unit_volume_U for s in S)
                              + sum(b.mp[k] * pr[k].volume_U_per_kg for k in K), doc="volume, U")
    b.mass_budget = pyo.Constraint(expr=b.mass <= b.mass_limit)
    b.volume_budget = pyo.Constraint(expr=b.volume <= b.volume_limit)
    obj = {"min_time": b.T_yr, "min_propellant": b.m_p}[cfg.objective]
    b.obj = pyo.Objective(expr=obj)
    if fixed:
        for name, y in (("form_factor", b.yF), ("storage", b.yS), ("propellant", b.yK)):
            for key in y:
                y[key].fix(1 if key == fixed[name] else 0)
        for s in S:
            b.n[s].fix(fixed["n"] if s == fixed["storage"] else 0)
    initialize(b, cfg)


def initialize(b: pyo.Block, cfg: SizingConfig) -> None:
    """A consistent point: the first options, no units, the largest power Eq. 8 allows.

    Forward evaluation of the same relations (rocket equation, burn time)."""
    k0 = next((k for k in b.K if b.yK[k].fixed and b.yK[k].value == 1), next(iter(b.K)))
    for y in (b.yF, b.yS, b.yK):
        first = next((i for i in y if y[i].fixed and y[i].value == 1), next(iter(y)))
        for i in y:
            if not y[i].fixed:
                y[i].set_value(1 if i == first else 0)
    for s in b.S:
        if not b.n[s].fixed:
            b.n[s].set_value(0)
    pr = {k.name: k for k in cfg.propellants}
    p_eq8 = cfg.p_solar * (cfg.period0_s - cfg.t_e0_s) / cfg.period0_s - cfg.p_bus
    p = min(max(p_eq8, cfg.p_min), cfg.p_max)
    m_dry = pyo.value(b.m_dry)
    g = pr[k0].per_dry_kg(cfg.dv)
    for k in b.K:
        on = k == k0
        b.md[k].set_value(m_dry if on else 0.0)
        b.mp[k].set_value(g * m_dry if on else 0.0)
        b.pk[k].set_value(p if on else 0.0)
    b.T.set_value(g * m_dry / (pr[k0].delta_kg_per_J * p))


def design(b: pyo.Block) -> dict:
    """The chosen options and the continuous decisions."""
    pick = {name: next(i for i in y if round(pyo.value(y[i])) == 1)
            for name, y in (("form_factor", b.yF), ("storage", b.yS), ("propellant", b.yK))}
    return {**pick, "n_storage_units": int(round(pyo.value(b.n[pick["storage"]]))),
            "power_W": pyo.value(b.p), "propellant_kg": pyo.value(b.m_p), "escape_days": pyo.value(b.T) / 86400,
            "mass_kg": pyo.value(b.mass), "mass_limit_kg": pyo.value(b.mass_limit),
            "volume_U": pyo.value(b.volume), "volume_limit_U": pyo.value(b.volume_limit),
            "objective": pyo.value(b.obj)}
