"""Component catalogs: the CSV files in ``data/`` loaded into frozen dataclasses.

Each file has a declared :class:`~sizing.tables.TableSchema` (columns, types, units,
ranges, unique key). :func:`load_catalog` validates every file of a folder, checks the
cross-references between files, and raises one :class:`~sizing.errors.InputError`
listing every violation. Values are converted to SI at this boundary (mg/s -> kg/s,
W h -> J, U stays U because volumes are budgeted in CubeSat units).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Mapping

from sizing.errors import InputError, InputIssue
from sizing.tables import Column, Row, TableSchema, read_table

WH = 3600.0  # J per W h
MG = 1e-6  # kg per mg
U_M3 = 1e-3  # m^3 per CubeSat unit (10 cm cube)

SOURCE = Column("source", "str", doc="where every number of the row comes from, or 'assumption: ...'")

# Physical ceilings of catalog numbers: generous for any small spacecraft, so a
# typing slip (1e300, a unit off by 1e6) is an input error, not a crash or hang in a solve.
MASS_MAX_KG = 500.0  # a part, or a whole small spacecraft: above ESPA Grande's 320 kg
VOLUME_MAX_U = 1000.0  # 1 m^3
POWER_MAX_W = 10000.0  # above any small-spacecraft bus or electric thruster
ISP_MAX_S = 20000.0  # above any electric thruster flown or tested
THRUST_MAX_MN = 10000.0  # 10 N
MDOT_MAX_MG_S = 1000.0  # 1 g/s
DELTA_MAX_MG_WS = 10.0  # mass flow per power: a thousand times the CAT's 0.01
ENERGY_MAX_WH = 1e5  # one storage unit
ENERGY_MAX_KJ = 3.6e5  # the same 100 kWh, in kJ (Eq. 11 coefficients)
COST_MAX_KUSD = 1e6  # a billion dollars
DOD_MIN = 0.01  # a unit allowed under 1 % depth of discharge stores nothing usable
ATOMIC_MASS_MAX_U = 300.0  # above the heaviest element known (oganesson, 294 u)
IONIZATION_MAX_EV = 30.0  # above the highest first ionization energy (helium, 24.6 eV)
DENSITY_MAX_KG_M3 = 25000.0  # above the densest element (osmium, 22,590 kg/m3)
PRESSURE_MAX_MPa = 100.0  # above any flight propellant tank (xenon tanks: 15-30 MPa)
TTPR_MAX_MN_KW = 1000.0  # above any electric thruster (gridded ion and Hall: 20-80 mN/kW)
CYCLE_LIFE_MAX = 1e8  # above any ultracapacitor's rated cycles (1e6)
DEG_B_MAX = 1.0  # a fade exponent per cycle of 1 empties a cell within a few cycles
LAUNCH_MASS_MAX_KG = 2e5  # above any launcher's payload to LEO
PRICE_MAX_KUSD_KG = 1e4  # ten million dollars a kilogram


def _num(name, unit, doc, **kw) -> Column:
    return Column(name, "float", unit, doc, **kw)


COMPONENTS = TableSchema(
    "components.csv",
    "component catalog (seed 000 Table 1, seed 002 Table 4)",
    (
        Column("vehicle", "str", doc="vehicle the row belongs to (cat-3u, lps-3u)"),
        Column("name", "str", doc="component name"),
        Column("subsystem", "str", doc="subsystem"),
        Column(
            "role",
            "enum",
            choices=("fixed", "thruster", "tank", "storage"),
            doc="fixed: always carried; thruster/tank: replaced by the chosen thruster and "
            "the propellant tank model; storage: extra energy storage",
        ),
        _num("mass_kg", "kg", "mass", minimum=0, maximum=MASS_MAX_KG),
        _num(
            "volume_U",
            "U",
            "volume in CubeSat units (1 U = 1000 cm^3)",
            minimum=0,
            required=False,
            maximum=VOLUME_MAX_U,
        ),
        _num("power_min_W", "W", "lowest operating power", minimum=0, required=False, maximum=POWER_MAX_W),
        _num("power_max_W", "W", "highest operating power", minimum=0, required=False, maximum=POWER_MAX_W),
        _num("cost_kusd", "kusd", "hardware cost", minimum=0, required=False, maximum=COST_MAX_KUSD),
        Column("maturity", "str", doc="design maturity, a row of growth_allowances.csv (off-the-shelf, modified, ...)"),
        SOURCE,
    ),
    key=("vehicle", "name"),
    references=(("maturity", "growth_allowances.csv", "maturity"),),
)

THRUSTERS = TableSchema(
    "thrusters.csv",
    "thruster catalog (CAT of seed 000, Table 2 of seed 002)",
    (
        Column("name", "str", doc="thruster name"),
        Column("technology", "str", doc="thruster technology"),
        _num("isp_s", "s", "specific impulse at the nominal point", positive=True, maximum=ISP_MAX_S),
        _num("power_min_W", "W", "lowest throttle power", positive=True, required=False, maximum=POWER_MAX_W),
        _num("power_max_W", "W", "highest throttle power", positive=True, required=False, maximum=POWER_MAX_W),
        _num("power_nom_W", "W", "nominal input power", positive=True, maximum=POWER_MAX_W),
        _num("thrust_nom_mN", "mN", "thrust at nominal power", positive=True, required=False, maximum=THRUST_MAX_MN),
        _num("mdot_nom_mg_s", "mg/s", "propellant mass flow at nominal power", positive=True, maximum=MDOT_MAX_MG_S),
        _num(
            "ttpr_mN_kW",
            "mN/kW",
            "thrust-to-power ratio as printed",
            positive=True,
            required=False,
            maximum=TTPR_MAX_MN_KW,
        ),
        _num("efficiency_pct", "%", "thruster efficiency as printed", minimum=0, maximum=100, required=False),
        _num("mass_kg", "kg", "thruster mass", positive=True, required=False, maximum=MASS_MAX_KG),
        _num("volume_U", "U", "thruster volume", positive=True, required=False, maximum=VOLUME_MAX_U),
        Column("propellant", "str", doc="propellant the datasheet quotes"),
        SOURCE,
    ),
    key=("name",),
    ordered=(("power_min_W", "power_nom_W", "power_max_W"),),
)

PROPELLANTS = TableSchema(
    "propellants.csv",
    "propellant catalog (Table 1 of seed 002 plus storage)",
    (
        Column("name", "str", doc="propellant name (I2, Xe, Ar)"),
        Column("element", "str", doc="element"),
        _num("atomic_mass_u", "u", "atomic mass", positive=True, maximum=ATOMIC_MASS_MAX_U),
        _num("ionization_energy_eV", "eV", "first ionization energy", positive=True, maximum=IONIZATION_MAX_EV),
        Column("phase", "enum", choices=("solid", "liquid", "gas", "supercritical"), doc="storage phase"),
        _num("density_kg_m3", "kg/m3", "storage density in the tank", positive=True, maximum=DENSITY_MAX_KG_M3),
        _num("storage_pressure_MPa", "MPa", "storage pressure", minimum=0, maximum=PRESSURE_MAX_MPa),
        SOURCE,
    ),
    key=("name",),
)

THRUSTER_PROPELLANTS = TableSchema(
    "thruster_propellants.csv",
    "thruster performance with each propellant",
    (
        Column("thruster", "str", doc="a name in thrusters.csv"),
        Column("propellant", "str", doc="a name in propellants.csv"),
        _num("isp_s", "s", "specific impulse with this propellant", positive=True, maximum=ISP_MAX_S),
        _num(
            "delta_mg_per_Ws",
            "mg/(W s)",
            "mass flow per input power (delta of Eq. 4, seed 000)",
            positive=True,
            maximum=DELTA_MAX_MG_WS,
        ),
        Column(
            "basis",
            "enum",
            choices=("paper", "datasheet", "assumption"),
            doc="paper or datasheet value, or an assumption explained in source",
        ),
        SOURCE,
    ),
    key=("thruster", "propellant"),
    references=(("thruster", "thrusters.csv", "name"), ("propellant", "propellants.csv", "name")),
)

ENERGY_STORAGE = TableSchema(
    "energy_storage.csv",
    "energy-storage units (18650 cell, ultracapacitor)",
    (
        Column("name", "str", doc="unit name"),
        Column("technology", "enum", choices=("li-ion", "ultracapacitor"), doc="technology"),
        _num("energy_Wh", "Wh", "energy of one new unit", positive=True, maximum=ENERGY_MAX_WH),
        _num("mass_kg", "kg", "mass of one unit", positive=True, maximum=MASS_MAX_KG),
        _num("volume_U", "U", "volume of one unit", positive=True, maximum=VOLUME_MAX_U),
        _num("max_dod", "-", "largest depth of discharge allowed", minimum=DOD_MIN, maximum=1),
        _num("cycle_life", "cycle", "rated cycle life", positive=True, required=False, maximum=CYCLE_LIFE_MAX),
        _num(
            "deg_A_kJ",
            "kJ",
            "A of Eq. 11, seed 000: e_b = A exp(-B c) + C",
            minimum=0,
            required=False,
            maximum=ENERGY_MAX_KJ,
        ),
        _num("deg_B_per_cycle", "1/cycle", "B of Eq. 11", minimum=0, required=False, maximum=DEG_B_MAX),
        _num("deg_C_kJ", "kJ", "C of Eq. 11", minimum=0, required=False, maximum=ENERGY_MAX_KJ),
        Column("maturity", "str", doc="design maturity, a row of growth_allowances.csv"),
        SOURCE,
    ),
    key=("name",),
    references=(("maturity", "growth_allowances.csv", "maturity"),),
)

GROWTH_ALLOWANCES = TableSchema(
    "growth_allowances.csv",
    "growth allowance (contingency) on a line's current best estimate, by design maturity",
    (
        Column("maturity", "str", doc="maturity category"),
        _num("mass_pct", "%", "mass growth allowance", minimum=0, maximum=100),
        _num("power_pct", "%", "power growth allowance", minimum=0, maximum=100),
        Column("meaning", "str", doc="what hardware the category covers"),
        SOURCE,
    ),
    key=("maturity",),
)

MARGINS = TableSchema(
    "margins.csv",
    "margins carried on a computed need: delta-V and propellant, by the standard",
    (
        Column("name", "str", doc="margin (low-thrust transfer, deterministic manoeuvre, propellant residuals)"),
        Column("kind", "enum", choices=("delta_v", "propellant"), doc="what the margin is on"),
        _num("pct", "%", "margin, per cent of the computed need", minimum=0, maximum=100),
        _num("minimum", "m/s", "least margin on a delta-V (the larger applies); 0 for none", minimum=0, maximum=1000),
        Column("meaning", "str", doc="where the margin applies"),
        SOURCE,
    ),
    key=("name",),
)

FORM_FACTORS = TableSchema(
    "form_factors.csv",
    "CubeSat form factors",
    (
        Column("name", "str", doc="form factor (3U, 6U)"),
        _num("volume_usable_U", "U", "usable internal volume", positive=True, maximum=VOLUME_MAX_U),
        _num("mass_max_kg", "kg", "standard mass limit", positive=True, maximum=MASS_MAX_KG),
        _num("mass_max_waiver_kg", "kg", "mass limit with a waiver", positive=True, maximum=MASS_MAX_KG),
        SOURCE,
    ),
    key=("name",),
    ordered=(("mass_max_kg", "mass_max_waiver_kg"),),
)

LAUNCH_VEHICLES = TableSchema(
    "launch_vehicles.csv",
    "very small launch vehicles (seed 002 Table 5)",
    (
        Column("name", "str", doc="launch vehicle"),
        Column("provider", "str", doc="provider"),
        _num("leo_capacity_kg", "kg", "payload mass to LEO", positive=True, maximum=LAUNCH_MASS_MAX_KG),
        _num("price_kusd_per_kg", "kusd/kg", "price per kg to LEO", positive=True, maximum=PRICE_MAX_KUSD_KG),
        SOURCE,
    ),
    key=("name",),
)

BASELINES = TableSchema(
    "baselines.csv",
    "paper baselines (the project's copy of shared/paper-baselines.csv)",
    (
        Column("id", "str", doc="stable baseline id"),
        Column("seed", "enum", choices=("000", "002"), doc="which paper"),
        Column("where", "str", doc="place in the paper"),
        Column("quantity", "str", doc="what the number is"),
        Column("value", "str", doc="the paper's value (a number, a range a-b, or a pattern)"),
        Column("unit", "str", doc="its unit"),
        Column("conditions", "str", required=False, doc="conditions stated with it"),
    ),
    key=("id",),
)

SCHEMAS: tuple[TableSchema, ...] = (
    COMPONENTS,
    THRUSTERS,
    PROPELLANTS,
    THRUSTER_PROPELLANTS,
    ENERGY_STORAGE,
    GROWTH_ALLOWANCES,
    MARGINS,
    FORM_FACTORS,
    LAUNCH_VEHICLES,
    BASELINES,
)


# --------------------------------------------------------------------------- records


@dataclass(frozen=True)
class Component:
    """A row of components.csv. Mass in kg, volume in U, power in W, cost in k$."""

    vehicle: str
    name: str
    subsystem: str
    role: str
    mass_kg: float
    volume_U: float | None
    power_min_W: float | None
    power_max_W: float | None
    cost_kusd: float | None
    maturity: str
    source: str


@dataclass(frozen=True)
class GrowthAllowance:
    """A row of growth_allowances.csv: the contingency carried on a line of this maturity,
    as a fraction of its current best estimate."""

    maturity: str
    mass_pct: float
    power_pct: float
    meaning: str
    source: str

    @property
    def mass(self) -> float:
        return self.mass_pct / 100.0

    @property
    def power(self) -> float:
        return self.power_pct / 100.0


@dataclass(frozen=True)
class Margin:
    """A row of margins.csv: a delta-V margin (``pct`` of the need, at least ``minimum``
    m/s) or a propellant margin (``pct`` of the margined need)."""

    name: str
    kind: str
    pct: float
    minimum: float
    meaning: str
    source: str

    def on_dv(self, dv: float) -> float:
        """The margined delta-V, m/s: dv plus the larger of pct and the minimum."""
        return dv + max(self.pct / 100.0 * dv, self.minimum)


@dataclass(frozen=True)
class Thruster:
    """A row of thrusters.csv, in SI: ``mdot_nom`` kg/s, ``thrust_nom`` N, powers W."""

    name: str
    technology: str
    isp_s: float
    power_min_W: float | None
    power_max_W: float | None
    power_nom_W: float
    thrust_nom_N: float | None
    mdot_nom_kg_s: float
    ttpr_mN_kW: float | None
    efficiency_pct: float | None
    mass_kg: float | None
    volume_U: float | None
    propellant: str
    source: str

    @property
    def power_range_W(self) -> tuple[float, float]:
        """Throttle range; a thruster without one runs only at its nominal power."""
        lo = self.power_min_W if self.power_min_W is not None else self.power_nom_W
        hi = self.power_max_W if self.power_max_W is not None else self.power_nom_W
        return lo, hi


@dataclass(frozen=True)
class Propellant:
    """A row of propellants.csv; ``density_kg_m3`` is the storage density."""

    name: str
    element: str
    atomic_mass_u: float
    ionization_energy_eV: float
    phase: str
    density_kg_m3: float
    storage_pressure_MPa: float
    source: str

    @property
    def volume_U_per_kg(self) -> float:
        """Tank volume per kg of propellant, U/kg."""
        return 1.0 / (self.density_kg_m3 * U_M3)


@dataclass(frozen=True)
class ThrusterPropellant:
    """Performance of a thruster with a propellant: Isp in s, ``delta`` in kg/J (Eq. 4)."""

    thruster: str
    propellant: str
    isp_s: float
    delta_kg_per_J: float
    basis: str
    source: str


@dataclass(frozen=True)
class EnergyStorage:
    """An energy-storage unit. ``energy_J`` is one new unit; Eq. 11 constants in J."""

    name: str
    technology: str
    energy_J: float
    mass_kg: float
    volume_U: float
    max_dod: float
    cycle_life: float | None
    deg_A_J: float | None
    deg_B_per_cycle: float | None
    deg_C_J: float | None
    maturity: str
    source: str

    @property
    def degrades(self) -> bool:
        return bool(self.deg_A_J) and bool(self.deg_B_per_cycle)

    @property
    def fade(self) -> tuple[float, float, float] | None:
        """Eq. 11 constants (A J, B per cycle, C J) of a unit that fades, else None; a missing
        C (a floor the source does not give) is 0."""
        return (self.deg_A_J, self.deg_B_per_cycle, self.deg_C_J or 0.0) if self.degrades else None


@dataclass(frozen=True)
class FormFactor:
    """A CubeSat form factor: usable volume U, mass limits kg."""

    name: str
    volume_usable_U: float
    mass_max_kg: float
    mass_max_waiver_kg: float
    source: str


@dataclass(frozen=True)
class LaunchVehicle:
    name: str
    provider: str
    leo_capacity_kg: float
    price_kusd_per_kg: float
    source: str


@dataclass(frozen=True)
class Baseline:
    id: str
    seed: str
    where: str
    quantity: str
    value: str
    unit: str
    conditions: str | None


@dataclass(frozen=True)
class Catalog:
    """Every catalog table of a folder, validated, keyed by name."""

    root: Path
    components: tuple[Component, ...]
    thrusters: Mapping[str, Thruster]
    propellants: Mapping[str, Propellant]
    thruster_propellants: Mapping[tuple[str, str], ThrusterPropellant]
    energy_storage: Mapping[str, EnergyStorage]
    growth_allowances: Mapping[str, GrowthAllowance]
    margins: Mapping[str, Margin]
    form_factors: Mapping[str, FormFactor]
    launch_vehicles: Mapping[str, LaunchVehicle]
    baselines: Mapping[str, Baseline]

    def vehicle(self, vehicle: str) -> tuple[Component, ...]:
        """Components of one vehicle (``cat-3u``), in file order."""
        return tuple(c for c in self.components if c.vehicle == vehicle)

    @property
    def vehicles(self) -> tuple[str, ...]:
        return tuple(dict.fromkeys(c.vehicle for c in self.components))

    def performance(self, thruster: str, propellant: str) -> ThrusterPropellant:
        return self.thruster_propellants[(thruster, propellant)]

    def propellants_for(self, thruster: str) -> tuple[str, ...]:
        """Propellants the catalog has performance data for with this thruster."""
        return tuple(p for (t, p) in self.thruster_propellants if t == thruster)

    def missing_pair(self, thruster: str, propellant: str) -> str | None:
        """Why the pair has no performance data, or None when it has."""
        if (thruster, propellant) in self.thruster_propellants:
            return None
        known = ", ".join(self.propellants_for(thruster)) or "none"
        return f"thruster_propellants.csv has no row for {thruster} with {propellant} (it has: {known})"


KEYED_TABLES = tuple(f.name for f in dataclasses.fields(Catalog) if f.name not in ("root", "components"))
"""The catalog tables keyed by name (mappings of :class:`Catalog`); ``components`` is a
sequence keyed by (vehicle, name)."""


def _component(r: Row) -> Component:
    return Component(**r.values)


def _thruster(r: Row) -> Thruster:
    v = dict(r.values)
    thrust = v.pop("thrust_nom_mN")
    mdot = v.pop("mdot_nom_mg_s")
    return Thruster(thrust_nom_N=None if thrust is None else thrust * 1e-3, mdot_nom_kg_s=mdot * MG, **v)


def _thruster_propellant(r: Row) -> ThrusterPropellant:
    v = dict(r.values)
    delta = v.pop("delta_mg_per_Ws")
    return ThrusterPropellant(delta_kg_per_J=delta * MG, **v)


def _storage(r: Row) -> EnergyStorage:
    v = dict(r.values)
    kj = {k: v.pop(k) for k in ("deg_A_kJ", "deg_C_kJ")}
    return EnergyStorage(
        energy_J=v.pop("energy_Wh") * WH,
        deg_A_J=None if kj["deg_A_kJ"] is None else kj["deg_A_kJ"] * 1e3,
        deg_C_J=None if kj["deg_C_kJ"] is None else kj["deg_C_kJ"] * 1e3,
        **v,
    )


def _check_references(
    schema: TableSchema, path: Path, rows: list[Row], tables: dict[str, list[Row]]
) -> list[InputIssue]:
    issues = []
    for column, other, other_key in schema.references:
        names = {r[other_key] for r in tables.get(other, [])}
        for r in rows:
            if r.ok and r[column] not in names:
                issues.append(
                    InputIssue(str(path), r.line, column, f"expected a {other_key} in {other}, got {r[column]!r}")
                )
    return issues


def _check_storage(path: Path, rows: list[Row]) -> list[InputIssue]:
    issues = []
    for r in rows:
        if r.ok and r["technology"] == "li-ion":
            for col in ("deg_A_kJ", "deg_B_per_cycle", "deg_C_kJ"):
                if r[col] is None:
                    issues.append(
                        InputIssue(str(path), r.line, col, "expected a number for a li-ion unit (Eq. 11 degradation)")
                    )
    return issues


def load_catalog(root: str | Path) -> Catalog:
    """Validate and load every catalog file in ``root``.

    Raises:
        InputError: listing every violation in every file.
    """
    root = Path(root)
    issues: list[InputIssue] = []
    if not root.is_dir():
        raise InputError([InputIssue(str(root), None, None, "expected a catalog folder")])
    tables: dict[str, list[Row]] = {}
    for schema in SCHEMAS:
        rows, found = read_table(root / schema.filename, schema)
        tables[schema.filename] = rows
        issues.extend(found)
    for schema in SCHEMAS:
        issues.extend(_check_references(schema, root / schema.filename, tables[schema.filename], tables))
    issues.extend(_check_storage(root / ENERGY_STORAGE.filename, tables[ENERGY_STORAGE.filename]))
    if issues:
        raise InputError(issues)
    tables = {name: [r for r in rows if r.ok] for name, rows in tables.items()}

    def by(key, rows, make):
        return MappingProxyType({key(r): make(r) for r in rows})

    return Catalog(
        root=root,
        components=tuple(_component(r) for r in tables[COMPONENTS.filename]),
        thrusters=by(lambda r: r["name"], tables[THRUSTERS.filename], _thruster),
        propellants=by(lambda r: r["name"], tables[PROPELLANTS.filename], lambda r: Propellant(**r.values)),
        thruster_propellants=by(
            lambda r: (r["thruster"], r["propellant"]), tables[THRUSTER_PROPELLANTS.filename], _thruster_propellant
        ),
        energy_storage=by(lambda r: r["name"], tables[ENERGY_STORAGE.filename], _storage),
        growth_allowances=by(
            lambda r: r["maturity"], tables[GROWTH_ALLOWANCES.filename], lambda r: GrowthAllowance(**r.values)
        ),
        margins=by(lambda r: r["name"], tables[MARGINS.filename], lambda r: Margin(**r.values)),
        form_factors=by(lambda r: r["name"], tables[FORM_FACTORS.filename], lambda r: FormFactor(**r.values)),
        launch_vehicles=by(lambda r: r["name"], tables[LAUNCH_VEHICLES.filename], lambda r: LaunchVehicle(**r.values)),
        baselines=by(lambda r: r["id"], tables[BASELINES.filename], lambda r: Baseline(**r.values)),
    )


def assumptions(catalog: Catalog) -> list[dict[str, str]]:
    """Every catalog row whose source says it rests on an assumption, for the report."""
    out = []

    def add(file, name, source):
        if "assumption" in source.lower():
            out.append({"file": file, "row": name, "source": source})

    for c in catalog.components:
        add(COMPONENTS.filename, f"{c.vehicle}/{c.name}", c.source)
    for t in catalog.thrusters.values():
        add(THRUSTERS.filename, t.name, t.source)
    for p in catalog.propellants.values():
        add(PROPELLANTS.filename, p.name, p.source)
    for tp in catalog.thruster_propellants.values():
        add(THRUSTER_PROPELLANTS.filename, f"{tp.thruster}/{tp.propellant}", tp.source)
    for s in catalog.energy_storage.values():
        add(ENERGY_STORAGE.filename, s.name, s.source)
    for g in catalog.growth_allowances.values():
        add(GROWTH_ALLOWANCES.filename, g.maturity, g.source)
    for m in catalog.margins.values():
        add(MARGINS.filename, m.name, m.source)
    for f in catalog.form_factors.values():
        add(FORM_FACTORS.filename, f.name, f.source)
    return out
