"""Scenarios: the TOML files in ``data/scenarios/`` loaded into frozen dataclasses.

A scenario names one study: the kind of study, the initial orbit, the vehicle (or the
discrete choices the sizing may make), the thrust strategy, the objective and solver
limits. Each section is a dataclass whose field metadata is its schema (type, unit,
bounds, catalog reference, description), so validation, defaults and the key reference
printed by ``sizing scenarios --keys`` come from one place.

Every violation is reported at once as ``path:line: section.key: message`` (the line
is found in the TOML text) and raises :class:`~sizing.errors.InputError`.
"""

from __future__ import annotations

import dataclasses
import datetime
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from formulations.core.constants import R_EARTH
from sizing.catalog import ENERGY_MAX_WH, MASS_MAX_KG, POWER_MAX_W, Catalog
from sizing.errors import InputError, InputIssue

KINDS = ("escape", "sizing", "lunar", "lps")
STRATEGIES = ("constant", "perigee")


@dataclass(frozen=True)
class ObjectiveKind:
    """One objective a scenario may name (``[objective] kind``): the summary key its value is
    reported under and that value's unit."""

    name: str
    summary_key: str
    unit: str


OBJECTIVE_KINDS = {
    o.name: o
    for o in (
        ObjectiveKind("min_time", "escape_days", "day"),
        ObjectiveKind("min_propellant", "propellant_kg", "kg"),
        ObjectiveKind("min_cells", "n_storage_units", "unit"),
        ObjectiveKind("min_volume", "propulsion_volume_U", "U"),
        ObjectiveKind("min_dose", "dose_krad", "krad"),
    )
}
"""The objective vocabulary, the one table of it: the escape and sizing studies report
their objective from it; the sizing MINLP's own subset and units are
:data:`formulations.vehicle_sizing.OBJECTIVE_UNITS`."""
OBJECTIVES = tuple(OBJECTIVE_KINDS)
ECLIPSE_MODELS = ("worst-case", "beta", "ephemeris")


def spec(
    default=dataclasses.MISSING,
    *,
    kind: str,
    doc: str,
    unit: str = "",
    lo=None,
    hi=None,
    choices: tuple = (),
    ref: str | None = None,
    positive: bool = False,
):
    """A scenario field with its schema in the metadata.

    Args:
        kind: ``float``, ``int``, ``bool``, ``str``, ``enum``, ``list``, ``date``.
        ref: a catalog table the value (or each list item) must name a row of:
            ``thrusters``, ``propellants``, ``energy_storage``, ``form_factors``,
            ``vehicles``.
    """
    meta = dict(kind=kind, doc=doc, unit=unit, lo=lo, hi=hi, choices=choices, ref=ref, positive=positive)
    if isinstance(default, (list, tuple)):
        return field(default_factory=lambda d=tuple(default): d, metadata=meta)
    return field(default=default, metadata=meta)


@dataclass(frozen=True)
class Orbit:
    """Initial orbit and eclipse model."""

    altitude_km: float = spec(
        500.0,
        kind="float",
        unit="km",
        lo=100.0,
        hi=1e6,
        doc="initial circular altitude above the Earth's equatorial radius (below the target radius)",
    )
    inclination_deg: float = spec(90.0, kind="float", unit="deg", lo=0.0, hi=180.0, doc="inclination")
    beta_deg: float = spec(
        0.0,
        kind="float",
        unit="deg",
        lo=-90.0,
        hi=90.0,
        doc="Sun beta angle (angle between the orbit plane and the Sun line)",
    )
    sun_synchronous: bool = spec(False, kind="bool", doc="sun-synchronous: beta follows the year (seed 000 Fig. 12)")
    eclipse: str = spec(
        "beta",
        kind="enum",
        choices=ECLIPSE_MODELS,
        doc="worst-case (beta 0, apogee in shadow), beta (fixed beta_deg, apogee on the "
        "night side), ephemeris (Sun through the year)",
    )
    start_date: str = spec("2015-03-20", kind="date", doc="mission start date (ISO), for the ephemeris")
    ltan_h: float = spec(
        6.0,
        kind="float",
        unit="h",
        lo=0.0,
        hi=24.0,
        doc="local time of the ascending node at the start (6 = dawn-dusk terminator), ephemeris model",
    )
    target_radius_km: float = spec(
        925000.0,
        kind="float",
        unit="km",
        positive=True,
        hi=1.5e6,
        doc="escape target: apogee (or radius) to reach, above the start orbit; Earth SOI of seed 000 "
        "(at most 1.5 million km, the Earth's Hill sphere: beyond it the Sun, which the escape model "
        "leaves out, dominates)",
    )

    @property
    def r0_m(self) -> float:
        """Radius of the initial circular orbit, m."""
        return R_EARTH + self.altitude_km * 1e3

    @property
    def target_m(self) -> float:
        """Radius (apogee) to reach, m."""
        return self.target_radius_km * 1e3

    @property
    def beta_rad(self) -> float:
        """Beta angle of the eclipse model, rad: 0 in the worst case (the longest shadow)."""
        return 0.0 if self.eclipse == "worst-case" else math.radians(self.beta_deg)


@dataclass(frozen=True)
class VehicleSpec:
    """A fixed vehicle (escape and lunar studies) or the defaults of a sizing study."""

    components: str = spec(
        "cat-3u", kind="str", ref="vehicles", doc="vehicle in components.csv whose fixed rows make the dry mass"
    )
    form_factor: str = spec("3U", kind="str", ref="form_factors", doc="bus form factor")
    mass_limit: str = spec(
        "waiver", kind="enum", choices=("standard", "waiver"), doc="which mass limit of the form factor applies"
    )
    thruster: str = spec("CAT", kind="str", ref="thrusters", doc="thruster")
    propellant: str = spec("I2", kind="str", ref="propellants", doc="propellant")
    storage: str = spec("18650 Li-ion", kind="str", ref="energy_storage", doc="extra energy-storage unit type")
    n_storage_units: int = spec(0, kind="int", lo=0, hi=400, doc="extra storage units carried")
    bus_battery_Wh: float = spec(
        25.0,
        kind="float",
        unit="W h",
        lo=0.0,
        hi=ENERGY_MAX_WH,
        doc="bus battery energy (XB1: 25 W h, seed 000 Sec II.B); at most the catalog's ceiling for one "
        "storage unit (sizing.catalog.ENERGY_MAX_WH)",
    )
    battery_fade: bool = spec(
        True, kind="bool", doc="Li-ion capacity fades with cycles (Eq. 11); seed 000 Sec IV.C treats it as constant"
    )
    m0_kg: float = spec(
        0.0,
        kind="float",
        unit="kg",
        lo=0.0,
        hi=MASS_MAX_KG,
        doc="initial mass; 0 = dry mass from components + storage + propellant (at most the catalog's "
        "small-spacecraft ceiling)",
    )
    propellant_kg: float = spec(
        0.0, kind="float", unit="kg", lo=0.0, hi=MASS_MAX_KG, doc="propellant loaded; 0 = as much as the mission needs"
    )
    use_growth_allowance: bool = spec(
        True,
        kind="bool",
        doc="size on maximum expected values: each mass line and the bus load carry the growth allowance "
        "of its maturity (growth_allowances.csv); false = current best estimates, as the papers size",
    )


@dataclass(frozen=True)
class Strategy:
    """How to fly: constant thrust (spiral) or one burn per orbit at perigee."""

    kind: str = spec("constant", kind="enum", choices=STRATEGIES, doc="thrust strategy")
    power_W: float = spec(
        10.0,
        kind="float",
        unit="W",
        positive=True,
        hi=POWER_MAX_W,
        doc="constant-thrust power (an upper bound when the battery limits it); outside the thruster's "
        "power range the study is infeasible and names the range",
    )
    battery_limited: bool = spec(
        False, kind="bool", doc="constant thrust at the largest power the energy constraints allow each orbit"
    )
    pointing_error_deg: float = spec(
        0.0,
        kind="float",
        unit="deg",
        lo=0.0,
        hi=89.0,
        doc="thrust pointing error (cos loss); below 90 deg, where the thrust still has a component along the velocity",
    )
    max_burn_min: float = spec(180.0, kind="float", unit="min", positive=True, doc="longest perigee burn")
    horizon_days: float = spec(
        3650.0,
        kind="float",
        unit="day",
        positive=True,
        hi=36525.0,
        doc="longest escape a study flies orbit by orbit; a slower design is infeasible "
        "(10 years: beyond a CubeSat's design life)",
    )


@dataclass(frozen=True)
class Power:
    """Power generation and consumption (seed 000 Sec V.A)."""

    solar_W: float = spec(
        30.0, kind="float", unit="W", positive=True, hi=POWER_MAX_W, doc="solar power collected in sun"
    )
    bus_W: float = spec(
        3.0, kind="float", unit="W", lo=0.0, hi=POWER_MAX_W, doc="bus power, always on (current best estimate)"
    )
    bus_maturity: str = spec(
        "off-the-shelf", kind="str", ref="growth_allowances", doc="maturity of the bus load, for its power allowance"
    )


@dataclass(frozen=True)
class Objective:
    """What to optimize."""

    kind: str = spec("min_time", kind="enum", choices=OBJECTIVES, doc="objective")
    max_escape_days: float = spec(
        0.0, kind="float", unit="day", lo=0.0, doc="escape-time bound for min_cells / min_volume (0 = none)"
    )
    pareto: tuple = spec(
        (),
        kind="list",
        choices=("min_propellant", "min_storage_volume"),
        doc="sizing: epsilon-constraint fronts of escape time against these",
    )
    probability: float = spec(
        0.0,
        kind="float",
        lo=0.0,
        hi=1.0,
        doc="sizing: the best design feasible (and within max_escape_days) with at least this probability "
        "under the uncertainty file objective.uncertainty; 0 = size on the nominal inputs",
    )
    uncertainty: str = spec(
        "", kind="str", doc="sizing to a probability: the uncertainty file (data/uncertainty/NAME.toml) of the spreads"
    )
    samples: int = spec(
        200, kind="int", lo=10, hi=100_000, doc="sizing to a probability: samples the design is sized on"
    )
    seed: int = spec(1, kind="int", lo=0, doc="sizing to a probability: seed of those samples")
    confidence: float = spec(
        0.95,
        kind="float",
        lo=0.5,
        hi=0.999,
        doc="sizing to a probability: the samples must show the probability with this one-sided confidence",
    )
    fresh_samples: int = spec(
        200,
        kind="int",
        lo=10,
        hi=100_000,
        doc="sizing to a probability: fresh samples (seed + 1) the chosen design is checked on",
    )


@dataclass(frozen=True)
class Margins:
    """Margins carried on the computed delta-V and propellant (rows of margins.csv)."""

    enabled: bool = spec(True, kind="bool", doc="carry the margins; false = the computed need only, as the papers size")
    delta_v: str = spec(
        "low-thrust transfer", kind="str", ref="margins", doc="the delta-V margin, a delta_v row of margins.csv"
    )
    propellant: str = spec(
        "propellant residuals", kind="str", ref="margins", doc="the propellant margin, a propellant row of margins.csv"
    )
    extra_pct: float = spec(
        0.0,
        kind="float",
        unit="%",
        lo=0.0,
        hi=1000.0,
        doc="a further delta-V margin on top of the standard's, per cent of the delta-V (what a sizing "
        "to a probability chooses)",
    )


@dataclass(frozen=True)
class Choices:
    """Discrete choices a sizing study may make (empty = the vehicle's value only)."""

    form_factors: tuple = spec((), kind="list", ref="form_factors", doc="allowed form factors")
    storages: tuple = spec((), kind="list", ref="energy_storage", doc="allowed storage technologies")
    propellants: tuple = spec((), kind="list", ref="propellants", doc="allowed propellants")
    thrusters: tuple = spec((), kind="list", ref="thrusters", doc="allowed thrusters")
    strategies: tuple = spec((), kind="list", choices=STRATEGIES, doc="allowed thrust strategies")
    n_storage_max: int = spec(100, kind="int", lo=0, hi=400, doc="largest storage-unit count considered")


@dataclass(frozen=True)
class SolverOptions:
    """Limits for the solvers of this study."""

    max_iter: int = spec(3000, kind="int", lo=1, doc="IPOPT iteration limit")
    time_limit_s: float = spec(
        600.0,
        kind="float",
        unit="s",
        positive=True,
        doc="wall-clock guard of each solve (iterations decide convergence; a lunar transfer "
        "guards at least 3x its iterations at the measured rate)",
    )
    tol: float = spec(1e-8, kind="float", positive=True, doc="IPOPT convergence tolerance")


@dataclass(frozen=True)
class Radiation:
    """Total ionizing dose after a year (AE8/AP8 + SHIELDOSE-2, plus solar protons)."""

    enabled: bool = spec(True, kind="bool", doc="compute the dose")
    shield_mil: float = spec(
        232.5,
        kind="float",
        unit="mil",
        positive=True,
        doc="aluminium shield for the headline dose (seed 000 Table 4: 232.5 mil)",
    )
    depths_mil: tuple = spec(
        (4.3, 83.0, 230.0, 460.0),
        kind="list_float",
        unit="mil",
        doc="shield thicknesses of the dose-depth table (seed 000 Sec III.E)",
    )
    electron_solar: str = spec("max", kind="enum", choices=("min", "max"), doc="AE8 solar-cycle version")
    proton_solar: str = spec("min", kind="enum", choices=("min", "max"), doc="AP8 solar-cycle version")
    solar_proton_krad: float = spec(
        1.1,
        kind="float",
        unit="krad",
        lo=0.0,
        doc="solar-proton dose at 1 AU added to the trapped dose (seed 000 Sec VI, JPL model)",
    )
    horizon_days: float = spec(365.25, kind="float", unit="day", positive=True, doc="exposure period")
    arg_perigee_deg: float = spec(
        0.0,
        kind="float",
        unit="deg",
        lo=-360.0,
        hi=360.0,
        doc="argument of perigee of elliptic orbits (0: perigee at the equator)",
    )


@dataclass(frozen=True)
class Constellation:
    """Lunar Positioning System constellation and its budgets (seed 002 Sec 4)."""

    inclination_deg: float = spec(60.0, kind="float", unit="deg", lo=0.0, hi=180.0, doc="Walker inclination i")
    satellites: int = spec(24, kind="int", lo=1, hi=400, doc="Walker T, satellites (a multiple of planes)")
    planes: int = spec(4, kind="int", lo=1, hi=100, doc="Walker P, planes")
    phasing: int = spec(1, kind="int", lo=0, hi=99, doc="Walker F, phasing (0 to planes - 1)")
    radius_km: float = spec(4000.0, kind="float", unit="km", lo=1800.0, hi=60000.0, doc="orbital radius")
    min_elev_deg: float = spec(10.0, kind="float", unit="deg", lo=0.0, hi=60.0, doc="elevation mask")
    grid_deg: float = spec(
        5.0,
        kind="float",
        unit="deg",
        lo=1.0,
        hi=30.0,
        doc="lunar-surface grid step (1-30 deg: a finer grid holds hundreds of millions of visibility "
        "samples; a coarser one can miss the worst latitude)",
    )
    time_steps: int = spec(48, kind="int", lo=4, hi=2000, doc="time samples over one orbital period")
    tx_power_W: float = spec(10.0, kind="float", unit="W", positive=True, hi=POWER_MAX_W, doc="transmit power")
    tx_gain_dB: float = spec(0.0, kind="float", unit="dB", doc="transmit antenna gain (isotropic: 0)")
    rx_gain_dB: float = spec(0.0, kind="float", unit="dB", doc="receive antenna gain")
    rx_threshold_dBW: float = spec(-160.0, kind="float", unit="dBW", doc="receiver threshold (GPS receiver limit)")
    link_margin_dB: float = spec(5.0, kind="float", unit="dB", lo=0.0, doc="link margin")
    frequency_MHz: float = spec(1575.42, kind="float", unit="MHz", positive=True, doc="carrier (GPS L1)")
    m0_kg: float = spec(6.5, kind="float", unit="kg", positive=True, hi=MASS_MAX_KG, doc="wet mass at GEO departure")
    dry_mass_kg: float = spec(
        4.5, kind="float", unit="kg", positive=True, hi=MASS_MAX_KG, doc="dry mass (seed 002 Table 4)"
    )
    transfer_scenario: str = spec(
        "",
        kind="str",
        doc="lunar-transfer scenario whose optimized arrival mass the fuel budget starts from "
        "(empty: use transfer_mf_m0)",
    )
    transfer_mf_m0: float = spec(
        0.8668,
        kind="float",
        lo=0.0,
        hi=1.0,
        doc="mass ratio of the lunar transfer when no transfer_scenario is named (seed 002 Table 3, 6.5 kg)",
    )
    size_satellite: bool = spec(
        False,
        kind="bool",
        doc="size the satellite first (propellant load and launches, a MINLP), then solve "
        "transfer_scenario's transfer again at the sized wet mass; m0_kg is then the "
        "wet-mass limit",
    )
    sizing_objective: str = spec(
        "min_cost",
        kind="enum",
        choices=("min_cost", "max_life"),
        doc="what the satellite sizing minimizes: launch and satellite cost (then the "
        "longest life), or the lifetime within launches_max",
    )
    life_min_years: float = spec(0.0, kind="float", unit="yr", lo=0.0, doc="lifetime the sizing must give")
    launches_max: int = spec(10, kind="int", lo=1, hi=100, doc="most launches the sizing may use")
    chain_passes: int = spec(
        3,
        kind="int",
        lo=1,
        hi=10,
        doc="sizing -> transfer passes at most (each re-sizes on the last transfer's delta-V)",
    )
    arrival: str = spec(
        "planar",
        kind="enum",
        choices=("planar", "spatial"),
        doc="how the chain's satellites reach their planes: a planar transfer then the plane change "
        "after arrival (Eq. 11), or a spatial transfer into the first plane, flown again a whole "
        "number of synodic months later into each of the others (needs size_satellite)",
    )
    plane_wait_months_max: int = spec(
        12,
        kind="int",
        lo=0,
        hi=36,
        doc="most synodic months a plane's satellites may wait in GEO after the first plane's "
        "departure (spatial arrival)",
    )
    plane_change_deg: float = spec(60.0, kind="float", unit="deg", lo=0.0, hi=180.0, doc="plane change after arrival")
    drift_deg_per_year: float = spec(2.0, kind="float", unit="deg/yr", lo=0.0, doc="inclination drift corrected yearly")
    sat_cost_kusd: float = spec(
        400.0, kind="float", unit="kusd", positive=True, doc="cost per satellite (seed 002 Sec 4.3.2 estimate)"
    )
    launch_leo_kg: float = spec(400.0, kind="float", unit="kg", positive=True, doc="launcher capacity to LEO")
    geo_leo_ratio: float = spec(0.4, kind="float", lo=0.0, hi=1.0, doc="GEO/LEO payload ratio")
    kick_isp_s: float = spec(
        300.0,
        kind="float",
        unit="s",
        lo=50.0,
        hi=500.0,
        doc="third-stage Isp (50-500 s: chemical stages, cold gas to hydrogen-oxygen)",
    )
    kick_structure: float = spec(0.2, kind="float", lo=0.0, hi=0.9, doc="third-stage structure fraction")
    dv0_kms: float = spec(
        1.2,
        kind="float",
        unit="km/s",
        lo=0.0,
        hi=10.0,
        doc="GEO departure impulse given by the third stage (at most 10 km/s: Earth escape from GEO is 1.3)",
    )
    search: bool = spec(
        False,
        kind="bool",
        doc="search Walker patterns for the fewest satellites with 4 usable everywhere; with size_satellite "
        "the chain flies the pattern found, its transfer solved to the pattern's radius",
    )
    search_radii_km: tuple = spec(
        (3000.0, 3500.0, 4000.0, 5000.0, 6000.0), kind="list_float", unit="km", doc="radii the search tries"
    )
    search_powers_W: tuple = spec(
        (10.0, 20.0, 40.0), kind="list_float", unit="W", doc="transmit powers the search tries"
    )
    search_inclinations_deg: tuple = spec(
        (50.0, 60.0, 70.0, 80.0), kind="list_float", unit="deg", doc="inclinations the search tries"
    )
    search_max_satellites: int = spec(48, kind="int", lo=4, hi=200, doc="largest constellation the search tries")
    search_max_planes: int = spec(6, kind="int", lo=1, hi=20, doc="most planes the search tries")


@dataclass(frozen=True)
class Transfer:
    """Minimum-fuel GEO-to-lunar-orbit low-thrust transfer (seed 002 Sec 3)."""

    m0_kg: float = spec(
        3.0, kind="float", unit="kg", positive=True, hi=MASS_MAX_KG, doc="mass after the GEO departure impulse"
    )
    departure_segments: int = spec(
        20,
        kind="int",
        lo=2,
        hi=2000,
        doc="Hermite-Simpson segments of the departure phase (GEO out to r_departure_km) "
        "before refinement, uniform in its clock",
    )
    cruise_segments: int = spec(150, kind="int", lo=2, hi=5000, doc="segments of the cruise phase before refinement")
    capture_segments: int = spec(
        1500,
        kind="int",
        lo=2,
        hi=20000,
        doc="segments of the capture phase (r_capture_km of the Moon down to the target orbit) before refinement",
    )
    r_departure_km: float = spec(
        100000.0,
        kind="float",
        unit="km",
        lo=50000.0,
        hi=300000.0,
        doc="distance from the Earth where the departure phase ends",
    )
    r_capture_km: float = spec(
        66000.0,
        kind="float",
        unit="km",
        lo=10000.0,
        hi=150000.0,
        doc="distance from the Moon where the capture phase starts",
    )
    refine_passes: int = spec(
        6, kind="int", lo=1, hi=40, doc="solves on refined meshes at most before the final every-segment split"
    )
    refine_max_pieces: int = spec(
        4, kind="int", lo=2, hi=16, doc="most pieces one segment is cut into in one refinement pass"
    )
    clock_c0: float = spec(
        3.0,
        kind="float",
        unit="1/TU",
        positive=True,
        doc="weight of physical time in the regularized clock dt/ds = 1/(c0 + n_E + n_M)",
    )
    r_target_km: float = spec(
        4000.0, kind="float", unit="km", lo=1800.0, hi=60000.0, doc="final circular lunar orbit radius"
    )
    band_km: float = spec(
        50.0, kind="float", unit="km", positive=True, doc="half-width of the final-radius band (Eq. 8)"
    )
    tf_min_days: float = spec(100.0, kind="float", unit="day", positive=True, doc="shortest transfer allowed")
    tf_max_days: float = spec(
        240.0, kind="float", unit="day", positive=True, doc="longest transfer allowed (at least tf_min_days)"
    )
    dv0_max_kms: float = spec(
        0.0, kind="float", unit="km/s", lo=0.0, doc="largest departure impulse; 0 = V_GEO / 2 as in Eq. 7"
    )
    scan_angles: int = spec(
        48, kind="int", lo=4, hi=720, doc="departure angles and Sun phases of the ballistic scan (each)"
    )
    scan_dv_ms: tuple = spec(
        (1150.0, 1170.0, 1190.0), kind="list_float", unit="m/s", doc="departure impulses of the ballistic scan"
    )
    scan_window_days: tuple = spec(
        (130.0, 175.0), kind="list_float", unit="day", doc="window in which the scan looks for the lunar pass"
    )
    candidates: int = spec(6, kind="int", lo=1, hi=100, doc="best scan arcs tried for the capture guess")
    capture_efficiency: float = spec(
        0.5,
        kind="float",
        lo=0.05,
        hi=0.95,
        doc="the capture guess's law thrusts where its rate of approach to the target orbit is at least "
        "this fraction of the best on the orbit; lower reaches the target sooner on more propellant",
    )
    starts: int = spec(
        1,
        kind="int",
        lo=1,
        hi=10,
        doc="captured guesses (the best, by their final mass) solved on the initial mesh; the best "
        "optimum among them is refined and verified",
    )
    use_stored: bool = spec(
        True,
        kind="bool",
        doc="start from the verified transfer of the same problem in the catalog folder's transfers/, "
        "if one is there (sizing.transfer_store; solved again or verified as stored: resolve_stored); "
        "false = from the guess",
    )
    resolve_stored: bool = spec(
        True,
        kind="bool",
        doc="with a stored transfer of the same problem (use_stored): true = solve both its meshes again "
        "and verify the result; false = take its every-segment split as it is and verify that by DOP853 "
        "segment by segment (seconds, where solving again takes minutes: the shipped scenarios' choice)",
    )
    compiled: bool = spec(
        False,
        kind="bool",
        doc="from the built-in guess, solve on the compiled path (CasADi derivatives, IPOPT in-process, "
        "the bang-bang structure: minutes) rather than the Pyomo block and the AMPL executable (hours; "
        "the path the shipped transfers were made on); a changed problem with a stored neighbour takes "
        "the compiled path either way",
    )
    continue_from: str = spec(
        "",
        kind="str",
        doc="lunar-transfer scenario, or LPS chain (the transfer it solved at the sized mass), "
        "whose optimum and multipliers start this one (continuation in mass, or in the time "
        "bounds at the same mass; empty = scan and capture guess at m0_kg)",
    )


SECTIONS: dict[str, type] = {
    "orbit": Orbit,
    "vehicle": VehicleSpec,
    "strategy": Strategy,
    "power": Power,
    "objective": Objective,
    "choices": Choices,
    "margins": Margins,
    "solver": SolverOptions,
    "radiation": Radiation,
    "constellation": Constellation,
    "transfer": Transfer,
}


@dataclass(frozen=True)
class Scenario:
    """One validated study definition."""

    name: str
    description: str
    kind: str
    path: Path
    orbit: Orbit = field(default_factory=Orbit)
    vehicle: VehicleSpec = field(default_factory=VehicleSpec)
    strategy: Strategy = field(default_factory=Strategy)
    power: Power = field(default_factory=Power)
    objective: Objective = field(default_factory=Objective)
    choices: Choices = field(default_factory=Choices)
    margins: Margins = field(default_factory=Margins)
    solver: SolverOptions = field(default_factory=SolverOptions)
    radiation: Radiation = field(default_factory=Radiation)
    constellation: Constellation = field(default_factory=Constellation)
    transfer: Transfer = field(default_factory=Transfer)
    in_default_report: bool = True
    """False for long studies that run only when named (``sizing report --scenario``, ``sizing solve``)."""

    def to_dict(self) -> dict[str, Any]:
        out = {"name": self.name, "description": self.description, "kind": self.kind}
        for sec in SECTIONS:
            out[sec] = dataclasses.asdict(getattr(self, sec))
        return out


# --------------------------------------------------------------------------- validation


def _locate(text: str, section: str | None, key: str | None) -> int | None:
    """Line of ``key =`` inside ``[section]`` (or of the section header), 1-based."""
    current = None
    header_line = None
    for i, line in enumerate(text.splitlines(), start=1):
        s = line.strip()
        m = re.match(r"^\[([^\]]+)\]", s)
        if m:
            current = m.group(1).strip()
            if current == section:
                header_line = i
            continue
        if key and current == section and re.match(rf"^{re.escape(key)}\s*=", s):
            return i
    return header_line


def _check_value(meta: dict, value: Any, catalog: Catalog | None) -> str | None:
    kind = meta["kind"]
    unit = f" ({meta['unit']})" if meta["unit"] else ""
    if kind == "bool":
        return None if isinstance(value, bool) else f"expected true or false, got {value!r}"
    if kind in ("float", "int"):
        ok_type = isinstance(value, int) if kind == "int" else isinstance(value, (int, float))
        if isinstance(value, bool) or not ok_type:
            noun = "a whole number" if kind == "int" else "a number"
            return f"expected {noun}{unit}, got {value!r}"
        if not math.isfinite(value):  # TOML allows nan and inf; no model takes them
            return f"expected a finite number{unit}, got {value!r}"
        lo, hi = meta["lo"], meta["hi"]
        if meta["positive"] and value <= 0:
            return f"expected a positive number{unit}, got {value!r}"
        if (lo is not None and value < lo) or (hi is not None and value > hi):
            if hi is None:
                return f"expected a number >= {lo:g}{unit}, got {value!r}"
            low = f"[{lo:g}" if lo is not None else "(0" if meta["positive"] else "(-inf"
            return f"expected a number in {low}, {hi:g}]{unit}, got {value!r}"
        return None
    if kind == "date":
        if isinstance(value, str) and re.match(r"^\d{4}-\d{2}-\d{2}$", value):
            try:
                datetime.date.fromisoformat(value)
                return None
            except ValueError as exc:  # 2027-02-30: the right shape, no such day
                return f"expected a date YYYY-MM-DD that exists, got {value!r} ({exc})"
        return f"expected a date YYYY-MM-DD, got {value!r}"
    if kind == "enum":
        if value in meta["choices"]:
            return None
        return "expected one of " + ", ".join(repr(c) for c in meta["choices"]) + f", got {value!r}"
    if kind == "str":
        if not isinstance(value, str) or not value:
            return f"expected a text, got {value!r}"
        return _check_ref(meta, value, catalog)
    if kind == "list_float":
        if (
            not isinstance(value, list)
            or not value
            or not all(
                isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v > 0 for v in value
            )
        ):
            return f"expected a list of positive numbers{unit}, got {value!r}"
        return None
    if kind == "list":
        if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
            return f"expected a list of names, got {value!r}"
        for v in value:
            if meta["choices"] and v not in meta["choices"]:
                return "expected items among " + ", ".join(repr(c) for c in meta["choices"]) + f", got {v!r}"
            err = _check_ref(meta, v, catalog)
            if err:
                return err
        return None
    raise AssertionError(kind)


def check_scenario(scn: "Scenario", catalog: Catalog | None = None) -> None:
    """Check a scenario built in Python (a sweep point, or one the caller made with
    ``dataclasses.replace``) against the same rules as a scenario file, so that NaN, inf
    or an out-of-range value never reaches a model however the scenario was made.

    Raises:
        InputError: naming the scenario's file and ``section.key`` of every bad value.
    """
    issues = []
    for sec in SECTIONS:
        obj = getattr(scn, sec)
        for f in dataclasses.fields(obj):
            if not f.metadata:
                continue
            value = getattr(obj, f.name)
            default = f.default_factory() if f.default_factory is not dataclasses.MISSING else f.default
            if value == default:  # a default stands (an empty name means "none")
                continue
            err = _check_value(f.metadata, list(value) if isinstance(value, tuple) else value, catalog)
            if err:
                issues.append(InputIssue(str(scn.path), None, f"{sec}.{f.name}", err))
    if not issues:
        sections = {sec: getattr(scn, sec) for sec in SECTIONS}
        issues = [InputIssue(str(scn.path), None, f"{sec}.{key}", m) for sec, key, m in _order_issues(sections)]
    if issues:
        raise InputError(issues)


def _order_issues(sections: dict[str, Any]) -> list[tuple[str, str, str]]:
    """Values each valid on its own that contradict each other: ``(section, key, message)``."""
    o, t, c = sections["orbit"], sections["transfer"], sections["constellation"]
    out = []
    if c.satellites % c.planes:
        out.append(
            (
                "constellation",
                "satellites",
                f"expected a multiple of constellation.planes = {c.planes}, got {c.satellites!r}",
            )
        )
    if c.phasing >= c.planes:
        out.append(
            (
                "constellation",
                "phasing",
                f"expected a Walker phasing 0 to constellation.planes - 1 = {c.planes - 1}, got {c.phasing!r}",
            )
        )
    if o.target_m <= o.r0_m:
        out.append(
            (
                "orbit",
                "target_radius_km",
                f"expected a radius above the start orbit's, {o.r0_m / 1e3:.6g} km (the Earth's radius plus "
                f"orbit.altitude_km = {o.altitude_km:g}), got {o.target_radius_km!r}",
            )
        )
    if t.tf_max_days < t.tf_min_days:
        out.append(
            (
                "transfer",
                "tf_max_days",
                f"expected at least transfer.tf_min_days = {t.tf_min_days:g}, got {t.tf_max_days!r}",
            )
        )
    if t.r_target_km + t.band_km >= t.r_capture_km:
        out.append(
            (
                "transfer",
                "r_target_km",
                f"expected the target orbit and its band (transfer.band_km = {t.band_km:g}) inside the capture "
                f"radius transfer.r_capture_km = {t.r_capture_km:g}, got {t.r_target_km!r}",
            )
        )
    return out


_REF_FILES = {
    "thrusters": "thrusters.csv",
    "propellants": "propellants.csv",
    "energy_storage": "energy_storage.csv",
    "form_factors": "form_factors.csv",
    "growth_allowances": "growth_allowances.csv",
    "margins": "margins.csv",
    "vehicles": "components.csv (vehicle column)",
}


def _check_ref(meta: dict, value: str, catalog: Catalog | None) -> str | None:
    ref = meta["ref"]
    if not ref or catalog is None:
        return None
    names = catalog.vehicles if ref == "vehicles" else getattr(catalog, ref)
    if value in names:
        return None
    return f"expected a row of {_REF_FILES[ref]}, got {value!r} (known: {', '.join(names)})"


def _build_section(
    cls: type, raw: dict, path: str, text: str, section: str, catalog: Catalog | None, issues: list[InputIssue]
):
    fields = {f.name: f for f in dataclasses.fields(cls)}
    values = {}
    for key, value in raw.items():
        line = _locate(text, section, key)
        if key not in fields:
            issues.append(
                InputIssue(path, line, f"{section}.{key}", "unknown key; expected one of " + ", ".join(fields))
            )
            continue
        err = _check_value(fields[key].metadata, value, catalog)
        if err:
            issues.append(InputIssue(path, line, f"{section}.{key}", err))
            continue
        values[key] = tuple(value) if isinstance(value, list) else value
    try:
        return cls(**values)
    except TypeError as exc:  # pragma: no cover - guarded by the checks above
        issues.append(InputIssue(path, _locate(text, section, None), section, str(exc)))
        return cls()


def load_scenario(path: str | Path, catalog: Catalog | None = None) -> Scenario:
    """Read and validate one scenario file, checking catalog references when given.

    Raises:
        InputError: listing every violation.
    """
    from sizing.files import read_toml

    path = Path(path)
    spath = str(path)
    text, data = read_toml(path, "a scenario")
    issues: list[InputIssue] = []
    name = path.stem
    top = {k: v for k, v in data.items() if not isinstance(v, dict)}
    for key in top:
        if key not in ("name", "description", "kind", "in_default_report"):
            issues.append(
                InputIssue(
                    spath,
                    _locate(text, None, key),
                    key,
                    "unknown key; expected name, description, kind, in_default_report or a section "
                    + ", ".join(f"[{s}]" for s in SECTIONS),
                )
            )
    if "name" in top and top["name"] != name:
        issues.append(
            InputIssue(
                spath, _locate(text, None, "name"), "name", f"expected the file name {name!r}, got {top['name']!r}"
            )
        )
    description = top.get("description")
    if not isinstance(description, str) or not description.strip():
        issues.append(
            InputIssue(spath, _locate(text, None, "description"), "description", "expected a one-line description")
        )
    kind = top.get("kind")
    if kind not in KINDS:
        issues.append(
            InputIssue(
                spath,
                _locate(text, None, "kind"),
                "kind",
                "expected one of " + ", ".join(repr(k) for k in KINDS) + f", got {kind!r}",
            )
        )
    sections = {}
    for sec, raw in data.items():
        if not isinstance(raw, dict):
            continue
        if sec not in SECTIONS:
            issues.append(
                InputIssue(
                    spath,
                    _locate(text, sec, None),
                    f"[{sec}]",
                    "unknown section; expected one of " + ", ".join(f"[{s}]" for s in SECTIONS),
                )
            )
            continue
        sections[sec] = _build_section(SECTIONS[sec], raw, spath, text, sec, catalog, issues)
    in_default = top.get("in_default_report", True)
    if not isinstance(in_default, bool):
        issues.append(
            InputIssue(
                spath,
                _locate(text, None, "in_default_report"),
                "in_default_report",
                f"expected true or false, got {in_default!r}",
            )
        )
    if not issues:
        full = {sec: sections.get(sec) or cls() for sec, cls in SECTIONS.items()}
        for sec, key, message in _order_issues(full):
            issues.append(
                InputIssue(spath, _locate(text, sec, key) or _locate(text, sec, None), f"{sec}.{key}", message)
            )
    if issues:
        raise InputError(issues)
    return Scenario(
        name=name, description=description.strip(), kind=kind, path=path, in_default_report=in_default, **sections
    )


def scenario_paths(root: str | Path) -> list[Path]:
    """Scenario files of a catalog folder (``<root>/scenarios/*.toml``), sorted by name."""
    return sorted(Path(root, "scenarios").glob("*.toml"))


def load_scenarios(root: str | Path, catalog: Catalog | None = None, names: list[str] | None = None) -> list[Scenario]:
    """Load the scenarios of a folder (all, or those named), reporting every issue at once."""
    paths = scenario_paths(root)
    by_name = {p.stem: p for p in paths}
    issues: list[InputIssue] = []
    chosen = paths
    if names:
        chosen = []
        for n in names:
            if n in by_name:
                chosen.append(by_name[n])
            else:
                issues.append(
                    InputIssue(str(Path(root, "scenarios")), None, n, "no such scenario; known: " + ", ".join(by_name))
                )
    out = []
    for p in chosen:
        try:
            out.append(load_scenario(p, catalog))
        except InputError as exc:
            issues.extend(exc.issues)
    if issues:
        raise InputError(issues)
    return out


def key_reference() -> list[dict[str, str]]:
    """Every scenario key with its type, unit, default and description (for help text)."""
    rows = []
    for sec, cls in SECTIONS.items():
        for f in dataclasses.fields(cls):
            m = f.metadata
            default = f.default if f.default is not dataclasses.MISSING else f.default_factory()
            dom = m["kind"]
            if m["choices"]:
                dom += " " + "|".join(m["choices"])
            if m["ref"]:
                dom += f" ({_REF_FILES[m['ref']]})"
            rows.append(
                {"key": f"{sec}.{f.name}", "type": dom, "unit": m["unit"], "default": repr(default), "doc": m["doc"]}
            )
    return rows


def check_references(scenarios: list[Scenario], catalog: Catalog) -> list[InputIssue]:
    """What a solve of these scenarios would refuse for an input reason, found without
    solving: a thruster and propellant with no row of ``thruster_propellants.csv``, a
    ``transfer.continue_from`` or ``constellation.transfer_scenario`` naming no scenario,
    one of the wrong kind, itself, or a cycle. ``sizing catalog check`` reports them."""
    from sizing.files import read_text

    by_name = {s.name: s for s in scenarios}
    issues: list[InputIssue] = []

    def issue(scn: Scenario, section: str, key: str, message: str) -> None:
        line = _locate(read_text(scn.path), section, key)
        issues.append(InputIssue(str(scn.path), line, f"{section}.{key}", message))

    for scn in scenarios:
        v = scn.vehicle
        if scn.kind in ("escape", "lunar", "lps") and (why := catalog.missing_pair(v.thruster, v.propellant)):
            issue(scn, "vehicle", "propellant", why)
        refs = []
        if scn.kind == "lunar" and scn.transfer.continue_from:
            refs.append(("transfer", "continue_from", scn.transfer.continue_from, ("lunar", "lps")))
        if scn.kind == "lps" and scn.constellation.transfer_scenario:
            refs.append(("constellation", "transfer_scenario", scn.constellation.transfer_scenario, ("lunar",)))
        for section, key, name, kinds in refs:
            other = by_name.get(name)
            if name == scn.name:
                issue(scn, section, key, "expected another scenario, got the scenario itself")
            elif other is None:
                issue(scn, section, key, f"expected a scenario of this folder, got {name!r}")
            elif other.kind not in kinds or (other.kind == "lps" and not other.constellation.size_satellite):
                want = "a lunar scenario" + (" or an LPS chain (size_satellite = true)" if "lps" in kinds else "")
                issue(scn, section, key, f"expected {want}, got {name!r} (kind {other.kind!r})")
    if not issues:
        from sizing.scenario_graph import in_dependency_order

        try:
            in_dependency_order(scenarios)
        except ValueError as exc:
            issues.append(InputIssue(str(scenarios[0].path.parent), None, "transfer.continue_from", str(exc)))
    return issues
