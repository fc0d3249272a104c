"""A vehicle assembled from the catalog and a scenario: the numbers the blocks take.

Bookkeeping only (sums of catalog rows); the physics that uses these numbers lives in
:mod:`formulations`. Budget rule, as in seed 000 Sec V.B (5.78 kg = 3.03 kg of Table 1
+ 1.35 kg of propellant + 28 cells; 2.88 U = 1.49 U + 0.27 U + 1.12 U):

* dry mass and volume = the vehicle's component rows (the thruster row replaced by the
  chosen thruster's own mass and volume when ``thrusters.csv`` has them) + storage units;
* propellant volume = propellant mass / storage density, on top of the minimum tank row.

Growth allowances (the practice of AIAA S-120A, with the per cents of
``growth_allowances.csv``): every mass line carries the allowance of its maturity, its
maximum expected value (MEV) = current best estimate (CBE) x (1 + allowance), and so does
the always-on bus load. With ``[vehicle] use_growth_allowance`` (the default) the studies
size on the MEVs; off, on the CBEs as the papers do. The propellant is not a growth line:
it is what the mission model computes for the MEV dry mass (its margin is in delta-V).
Volume carries no allowance (a CubeSat's volume is set by drawings early).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping

from formulations.core.propulsion import margined_dv
from sizing.catalog import (
    WH,
    Catalog,
    Component,
    EnergyStorage,
    FormFactor,
    GrowthAllowance,
    Propellant,
    Thruster,
    ThrusterPropellant,
)
from sizing.errors import InputError, InputIssue
from sizing.scenario import Scenario


@dataclass(frozen=True)
class Vehicle:
    """Numbers of one vehicle design (SI, volumes in U)."""

    name: str
    components: tuple[Component, ...]
    thruster: Thruster
    propellant: Propellant
    performance: ThrusterPropellant
    storage: EnergyStorage
    n_storage: int
    bus_battery_J: float
    bus_cell: EnergyStorage | None
    """The catalog's Li-ion cell, whose Eq. 11 fade the bus battery follows."""
    form_factor: FormFactor
    mass_limit_kg: float
    allowances: Mapping[str, GrowthAllowance] | None = None
    """Growth allowance per maturity; None sizes on current best estimates."""
    bus_power_cbe_W: float = 0.0
    bus_maturity: str = "off-the-shelf"

    def growth(self, maturity: str) -> GrowthAllowance | None:
        """The allowance a line of this maturity carries, or None when sizing on CBEs."""
        return None if self.allowances is None else self.allowances[maturity]

    def mass_mev(self, cbe: float, maturity: str) -> float:
        """Maximum expected mass of a line: CBE x (1 + allowance), kg."""
        g = self.growth(maturity)
        return cbe * (1.0 + (g.mass if g else 0.0))

    @property
    def bus_power_W(self) -> float:
        """Always-on bus load the studies size on (its MEV when allowances are on), W."""
        g = self.growth(self.bus_maturity)
        return self.bus_power_cbe_W * (1.0 + (g.power if g else 0.0))

    @property
    def base_mass_kg(self) -> float:
        """Mass of everything but storage units and propellant (MEV when allowances are on), kg."""
        return sum(self.mass_mev(self._mass(c), c.maturity) for c in self.components)

    @property
    def base_mass_cbe_kg(self) -> float:
        """The same, current best estimate, kg."""
        return sum(self._mass(c) for c in self.components)

    @property
    def base_volume_U(self) -> float:
        """Volume of everything but storage units and propellant, U."""
        return sum(self._volume(c) for c in self.components)

    @property
    def storage_mass_kg(self) -> float:
        return self.mass_mev(self.n_storage * self.storage.mass_kg, self.storage.maturity)

    @property
    def dry_mass_cbe_kg(self) -> float:
        return self.base_mass_cbe_kg + self.n_storage * self.storage.mass_kg

    @property
    def storage_volume_U(self) -> float:
        return self.n_storage * self.storage.volume_U

    @property
    def dry_mass_kg(self) -> float:
        return self.base_mass_kg + self.storage_mass_kg

    @property
    def dry_volume_U(self) -> float:
        return self.base_volume_U + self.storage_volume_U

    @property
    def storage_energy_J(self) -> float:
        """Installed energy of the extra storage units, new, J."""
        return self.n_storage * self.storage.energy_J

    def propellant_volume_U(self, m_prop: float) -> float:
        return m_prop * self.propellant.volume_U_per_kg

    def mass_lines(self, m_prop: float) -> list[dict]:
        """The mass budget line by line: CBE, maturity, allowance and MEV (kg), then the
        storage units and the propellant (no allowance: a mission-model output)."""
        lines = [(c.name, self._mass(c), c.maturity) for c in self.components]
        if self.n_storage:
            lines.append(
                (
                    f"{self.n_storage} x {self.storage.name}",
                    self.n_storage * self.storage.mass_kg,
                    self.storage.maturity,
                )
            )
        out = []
        for name, cbe, maturity in lines:
            g = self.growth(maturity)
            pct = g.mass_pct if g else 0.0
            out.append(
                {
                    "line": name,
                    "maturity": maturity,
                    "cbe_kg": cbe,
                    "allowance_pct": pct,
                    "allowance_kg": cbe * pct / 100.0,
                    "mev_kg": cbe * (1 + pct / 100.0),
                }
            )
        out.append(
            {
                "line": f"propellant ({self.propellant.name})",
                "maturity": "mission model",
                "cbe_kg": m_prop,
                "allowance_pct": 0.0,
                "allowance_kg": 0.0,
                "mev_kg": m_prop,
            }
        )
        return out

    def _mass(self, c: Component) -> float:
        if c.role == "thruster" and self.thruster.mass_kg is not None:
            return self.thruster.mass_kg
        return c.mass_kg

    def _volume(self, c: Component) -> float:
        if c.role == "thruster" and self.thruster.volume_U is not None:
            return self.thruster.volume_U
        return c.volume_U or 0.0


def assemble(
    scn: Scenario,
    cat: Catalog,
    *,
    form_factor: str | None = None,
    storage: str | None = None,
    n_storage: int | None = None,
    propellant: str | None = None,
    thruster: str | None = None,
) -> Vehicle:
    """The scenario's vehicle, with any discrete choice overridden by keyword.

    Raises:
        InputError: when the catalog has no performance data for the thruster and
            propellant pair (``thruster_propellants.csv``).
    """
    v = scn.vehicle
    t_name = thruster or v.thruster
    p_name = propellant or v.propellant
    if (why := cat.missing_pair(t_name, p_name)) is not None:
        raise InputError([InputIssue(str(scn.path), None, "vehicle.propellant", why)])
    ff = cat.form_factors[form_factor or v.form_factor]
    limit = ff.mass_max_waiver_kg if v.mass_limit == "waiver" else ff.mass_max_kg
    return Vehicle(
        name=v.components,
        components=cat.vehicle(v.components),
        thruster=cat.thrusters[t_name],
        propellant=cat.propellants[p_name],
        performance=cat.performance(t_name, p_name),
        storage=cat.energy_storage[storage or v.storage],
        n_storage=v.n_storage_units if n_storage is None else n_storage,
        bus_battery_J=v.bus_battery_Wh * WH,
        bus_cell=next((s for s in cat.energy_storage.values() if s.degrades), None),
        form_factor=ff,
        mass_limit_kg=limit,
        allowances=cat.growth_allowances if v.use_growth_allowance else None,
        bus_power_cbe_W=scn.power.bus_W,
        bus_maturity=scn.power.bus_maturity,
    )


@dataclass(frozen=True)
class PropellantMargins:
    """The margins a scenario carries (``[margins]`` and margins.csv): the delta-V margin as
    a fraction and a least m/s, the extra fraction a sizing to a probability adds, and
    the residual fraction. All zero when ``[margins] enabled = false``."""

    dv_fraction: float = 0.0
    dv_min: float = 0.0
    extra: float = 0.0
    residual: float = 0.0
    dv_source: str = ""
    residual_source: str = ""

    def dv_load(self, dv: float) -> float:
        """The delta-V the propellant is loaded for, m/s."""
        return float(margined_dv(dv, self.dv_fraction, self.dv_min, self.extra))

    def usable(self, loaded: float) -> float:
        """The part of a load a flight can burn, kg."""
        return loaded / (1.0 + self.residual)

    def lines(self, used: float, loaded: float) -> dict[str, float]:
        """The propellant budget: computed need, margin (delta-V margin, or the reserve of a
        given load), residuals, loaded; kg."""
        usable = self.usable(loaded)
        return {
            "need_kg": used,
            "margin_kg": usable - used,
            "residual_kg": loaded - usable,
            "loaded_kg": loaded,
        }


def propellant_margins(scn: Scenario, cat: Catalog) -> PropellantMargins:
    """The scenario's margins from margins.csv.

    Raises:
        InputError: a ``[margins]`` row of the wrong kind.
    """
    m = scn.margins
    if not m.enabled:
        return PropellantMargins()
    rows = {}
    for key, kind in (("delta_v", "delta_v"), ("propellant", "propellant")):
        row = cat.margins[getattr(m, key)]
        if row.kind != kind:
            raise InputError(
                [
                    InputIssue(
                        str(scn.path),
                        None,
                        f"margins.{key}",
                        f"expected a {kind} row of margins.csv, got {row.name!r} (a {row.kind} margin)",
                    )
                ]
            )
        rows[key] = row
    dv, prop = rows["delta_v"], rows["propellant"]
    return PropellantMargins(
        dv.pct / 100.0,
        dv.minimum,
        m.extra_pct / 100.0,
        prop.pct / 100.0,
        f"{dv.name}: {dv.source}",
        f"{prop.name}: {prop.source}",
    )
