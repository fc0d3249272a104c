"""Total ionizing dose along a trajectory (seed 000 Sec III.E, Table 4).

The chain SPENVIS uses, with IRBEM through spacepy (offline):

1. trapped electron and proton differential fluxes from AE8 and AP8 at sampled
   positions, in the B/B0 and L of each model's own multipole field (Jensen & Cain 1960,
   GSFC 12/66: :data:`AE8_AP8_FIELD`; the South Atlantic Anomaly is in), cm^-2 s^-1 MeV^-1;
2. integrated over the trajectory into fluence spectra, cm^-2 MeV^-1;
3. folded through the SHIELDOSE-2 dose-depth model: dose at the centre of a solid
   aluminium sphere (exposure from all directions), silicon detector, rad.

Positions are sampled uniformly in time along each orbit (mean anomaly), for a subset
of the trajectory's orbits, each standing for the orbits around it. Earth-fixed
positions use the Earth's rotation from GMST. The paper used AGI's APEXRAD (ref. 42),
a different model, so agreement is expected in order of magnitude, not to the percent.
"""

from __future__ import annotations

import ctypes
import hashlib
from dataclasses import dataclass

import numpy as np

from formulations.core.constants import DAY, MU_EARTH

ENERGY_E_MEV = np.geomspace(0.04, 7.0, 25)
"""Electron energy grid, MeV (the AE8 range)."""
ENERGY_P_MEV = np.geomspace(0.1, 400.0, 25)
"""Proton energy grid, MeV (the AP8 range)."""
MIL_MM = 0.0254
"""Millimetres per mil."""
DEPTH_GRID_MIL = np.geomspace(1.0, 2000.0, 45)
"""Aluminium depths SHIELDOSE-2 is evaluated on, mil."""
EARTH_RATE = 7.2921150e-5
"""Earth's rotation rate, rad/s."""
RE_IRBEM_KM = 6371.2
"""Earth radius IRBEM uses for GEO coordinates, km."""


@dataclass(frozen=True)
class OrbitSpan:
    """One sampled orbit standing for ``duration`` seconds of flight.

    Attributes:
        t: start time after the epoch, s; r_p, r_a: perigee and apogee radius, m;
        duration: flight time this orbit represents, s.
    """

    t: float
    r_p: float
    r_a: float
    duration: float


def _gmst(epoch: str, t_s):
    """Greenwich mean sidereal angle, rad (IAU 1982, enough for Earth-fixed longitudes)."""
    from astropy.time import Time

    jd0 = Time(epoch, scale="utc").jd
    d = jd0 - 2451545.0 + np.asarray(t_s) / DAY
    return np.radians((280.46061837 + 360.98564736629 * d) % 360.0)


def sample_positions(
    spans: list[OrbitSpan], incl: float, raan: float, argp: float = 0.0, per_orbit: int = 64, mu=MU_EARTH
):
    """Inertial positions (m), times (s) and time weights (s) of each span's samples.

    Samples are uniform in eccentric anomaly, so the short perigee passage of a long
    orbit (where the belts are) is sampled densely; each sample weighs the time it stands
    for, ``duration (1 - e cos E) / n``, which sums to the span's duration.
    """
    xs, ts, ws = [], [], []
    E = (np.arange(per_orbit) + 0.5) / per_orbit * 2 * np.pi
    ci, si, cO, sO, cw, sw = np.cos(incl), np.sin(incl), np.cos(raan), np.sin(raan), np.cos(argp), np.sin(argp)
    P_hat = np.array([cO * cw - sO * sw * ci, sO * cw + cO * sw * ci, sw * si])
    Q_hat = np.array([-cO * sw - sO * cw * ci, -sO * sw + cO * cw * ci, cw * si])
    for s in spans:
        a = 0.5 * (s.r_p + s.r_a)
        e = (s.r_a - s.r_p) / (s.r_a + s.r_p)
        x = a * (np.cos(E) - e)
        y = a * np.sqrt(1 - e * e) * np.sin(E)
        period = 2 * np.pi * np.sqrt(a**3 / mu)
        M = E - e * np.sin(E)
        xs.append(np.outer(x, P_hat) + np.outer(y, Q_hat))
        ts.append(s.t + M / (2 * np.pi) * period)
        ws.append(s.duration * (1 - e * np.cos(E)) / per_orbit)
    return np.concatenate(xs), np.concatenate(ts), np.concatenate(ws)


AE8_AP8_MODEL = {("e", "min"): 1, ("e", "max"): 2, ("p", "min"): 3, ("p", "max"): 4}
"""IRBEM's number of each (species, solar-cycle) version of AE8/AP8."""

AE8_AP8_FIELD = {1: 2, 2: 2, 3: 2, 4: 3}
"""IRBEM internal field (``options(5)``) each AE8/AP8 version is ordered on, as IRBEM's own
``fly_in_nasa_aeap1`` chooses it (``AE8_AP8.f``): Jensen & Cain 1960 (2) for AE8MIN, AE8MAX
and AP8MIN, GSFC 12/66 updated to 1970 (3) for AP8MAX. A model's maps are in B/B0 and L of
its own field, not of today's IGRF; both fields have the South Atlantic Anomaly."""

_NTIME_MAX, _NENE_MAX = 100_000, 25
"""Array sizes IRBEM is compiled with (``ntime_max.inc``; ``nene_max`` of ``AE8_AP8.f``)."""

_FIELD_CACHE: dict = {}
"""The last few :func:`field_coordinates` results by (positions, epoch, field): the electron and
proton fluxes at the same samples share one field-line trace, and so do the solar-cycle
variants of a dose (:func:`trapped_flux`)."""

_FIELD_CACHE_SIZE = 4
"""Entries :data:`_FIELD_CACHE` keeps (each two floats a sample; a dose has about 30,000)."""


def _earth_fixed_re(x_eci_m, t_s, epoch: str) -> np.ndarray:
    """GEO positions, Earth radii (IRBEM's), of inertial positions at times after the epoch."""
    theta = _gmst(epoch, t_s)
    c, s = np.cos(theta), np.sin(theta)
    x = np.asarray(x_eci_m, dtype=float)
    return np.stack([c * x[:, 0] + s * x[:, 1], -s * x[:, 0] + c * x[:, 1], x[:, 2]], axis=1) / (RE_IRBEM_KM * 1e3)


def _ptr(a: np.ndarray, ctype):
    return a.ctypes.data_as(ctypes.POINTER(ctype))


def _irbem_dates(epoch: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """IRBEM's year, day-of-year and UT (s) arrays, every point at 0 h of ``epoch``."""
    import datetime

    day = datetime.date.fromisoformat(epoch)
    nt = _NTIME_MAX
    return np.full(nt, day.year, np.int32), np.full(nt, day.timetuple().tm_yday, np.int32), np.zeros(nt)


def _flux_table(flux: np.ndarray, n: int, n_energies: int) -> np.ndarray:
    """IRBEM's flux output (Fortran order: [energy, point]) as (n, n_energies), with its
    fill values (points outside the model) as zero."""
    f = flux.reshape(_NENE_MAX, _NTIME_MAX)[:n_energies, :n].T
    return np.where((f > 0) & np.isfinite(f) & (f < 1e30), f, 0.0)


def field_coordinates(geo_re, epoch: str, field: int) -> tuple[np.ndarray, np.ndarray]:
    """McIlwain L and B/B0 at GEO positions (Earth radii) in IRBEM internal field ``field``
    (:data:`AE8_AP8_FIELD`), the coordinates AE8/AP8 are mapped in.

    The field-line trace of IRBEM's ``make_lstar1`` without L* (``options(1) = 0``), with
    B0 from McIlwain's dipole moment, ``B0 = 31165.3 / L^3`` nT, and negative L (field lines
    through the Earth) made positive: what ``fly_in_nasa_aeap1`` does inside before its
    flux lookup. The fluxes from the two agree to 2.6e-5 relative at most, the same points
    in and out of the belts (``test_radiation`` holds them to 1e-4); where inside IRBEM the
    two traces part is not known (not the L* options, which change nothing here). Field
    epoch: the mission start (the positions' time enters only through the frame rotation
    done before this).
    """
    from spacepy.irbempy import int4, irbemlib, real8

    geo = np.ascontiguousarray(geo_re, dtype=float)
    key = (hashlib.blake2b(geo.tobytes(), digest_size=16).digest(), geo.shape, epoch, field)
    if key in _FIELD_CACHE:
        return _FIELD_CACHE[key]
    nt = _NTIME_MAX
    year, doy, ut = _irbem_dates(epoch)
    magin = np.zeros((nt, 25))  # external-field inputs: none (kext 0)
    bbo, lm = np.empty(len(geo)), np.empty(len(geo))
    for lo in range(0, len(geo), nt):
        g = geo[lo : lo + nt]
        n = len(g)
        xin = [np.zeros(nt) for _ in range(3)]
        for k in range(3):
            xin[k][:n] = g[:, k]
        out = [np.zeros(nt) for _ in range(6)]  # Lm, L*, B local, B min, XJ, MLT
        irbemlib.make_lstar1(
            int4(n),
            int4(0),  # no external field
            (int4 * 5)(0, 0, 2, 0, field),  # no L*; IGRF yearly (unused here); the L* resolution of fly_in
            int4(1),  # GEO cartesian
            _ptr(year, int4 * nt),
            _ptr(doy, int4 * nt),
            _ptr(ut, real8 * nt),
            *(_ptr(v, real8 * nt) for v in xin),
            _ptr(magin, (real8 * 25) * nt),
            *(_ptr(v, real8 * nt) for v in out),
        )
        L = out[0][:n]
        L = np.where((L <= 0) & (L != -1e31), -L, L)
        lm[lo : lo + n] = L
        bbo[lo : lo + n] = out[2][:n] / (31165.3 / L**3)
    bbo.setflags(write=False)
    lm.setflags(write=False)
    if len(_FIELD_CACHE) >= _FIELD_CACHE_SIZE:
        _FIELD_CACHE.pop(next(iter(_FIELD_CACHE)))
    _FIELD_CACHE[key] = (bbo, lm)
    return bbo, lm


def ae8_ap8_flux(bbo, lm, model: int, energies) -> np.ndarray:
    """AE8/AP8 differential flux at (B/B0, L) points, shape (n, len(energies)), cm^-2 s^-1
    MeV^-1 (IRBEM's ``get_AE8_AP8_flux``); points outside the model get zero."""
    from spacepy.irbempy import int4, irbemlib, real8

    nt, ne = _NTIME_MAX, _NENE_MAX
    energy = np.zeros((2, ne), order="F")
    energy[0, : len(energies)] = energies
    out = np.zeros((len(lm), len(energies)))
    for lo in range(0, len(lm), nt):
        n = min(nt, len(lm) - lo)
        b, L = np.zeros(nt), np.zeros(nt)
        b[:n], L[:n] = bbo[lo : lo + n], lm[lo : lo + n]
        flux = np.zeros(nt * ne)
        irbemlib.get_ae8_ap8_flux(
            int4(n),
            int4(model),
            int4(1),  # differential
            int4(len(energies)),
            _ptr(energy, (real8 * 2) * ne),
            _ptr(b, real8 * nt),
            _ptr(L, real8 * nt),
            _ptr(flux, (real8 * nt) * ne),
        )
        out[lo : lo + n] = _flux_table(flux, n, len(energies))
    return out


def trapped_flux(x_eci_m, t_s, epoch: str, species: str, solar: str = "max") -> np.ndarray:
    """AE8/AP8 differential flux at the samples, shape (n, n_energies), cm^-2 s^-1 MeV^-1.

    Args:
        species: ``e`` (AE8, ``ENERGY_E_MEV``) or ``p`` (AP8, ``ENERGY_P_MEV``).
        solar: ``max`` or ``min``, the solar-cycle version of the model.
    Points outside the model (beyond the belts) get zero flux. The field coordinates are
    traced once per set of samples and field (:func:`field_coordinates`), so the electron
    flux and the proton flux at the same samples cost about one trace.
    """
    model = AE8_AP8_MODEL[(species, solar)]
    bbo, lm = field_coordinates(_earth_fixed_re(x_eci_m, t_s, epoch), epoch, AE8_AP8_FIELD[model])
    return ae8_ap8_flux(bbo, lm, model, ENERGY_E_MEV if species == "e" else ENERGY_P_MEV)


def dose_depth(fluence_e, fluence_p, depths_mil, solar_p_fluence=None, detector: int = 3) -> dict:
    """SHIELDOSE-2 dose at the centre of solid aluminium spheres, rad (silicon by default).

    Args:
        fluence_e, fluence_p: trapped electron and proton fluence spectra on
            ``ENERGY_E_MEV`` and ``ENERGY_P_MEV``, cm^-2 MeV^-1.
        depths_mil: aluminium thicknesses, mil.
    Returns:
        ``{"depth_mil", "total", "electron", "bremsstrahlung", "proton"}`` arrays, rad.
    """
    import spacepy.irbempy as ib

    # SHIELDOSE-2 (through spacepy) needs a dense depth grid: on a sparse one it returns
    # wrong or zero doses. Evaluate on a fixed log grid, interpolate log-log.
    grid = DEPTH_GRID_MIL
    sd = ib.Shieldose2()
    sd.set_shielding(depths=grid, units="Mil")
    # Zero bins break the log interpolation inside; the wrapper also sizes every proton
    # array by the untrapped-proton grid, so that grid is set to the trapped one (with a
    # negligible fluence: the solar-proton dose is an input of its own).
    floor = 1e-20
    sd.set_flux(np.maximum(np.asarray(fluence_e, dtype=float), floor), ENERGY_E_MEV, species="e")
    sd.set_flux(np.maximum(np.asarray(fluence_p, dtype=float), floor), ENERGY_P_MEV, species="p_tr")
    sd.set_flux(np.full(len(ENERGY_P_MEV), floor), ENERGY_P_MEV, species="p_un")
    sd.get_dose(detector=detector, nucmeth=1)
    r = sd.results
    sphere = 2  # columns: semi-infinite slab, finite slab, centre of a solid sphere
    depths = np.asarray(depths_mil, dtype=float)

    def at(key):
        y = np.maximum(np.asarray(r[key])[:, sphere], 1e-300)
        return np.exp(np.interp(np.log(depths), np.log(grid), np.log(y)))

    return {
        "depth_mil": depths,
        "total": at("dose_total"),
        "electron": at("dose_electron"),
        "bremsstrahlung": at("dose_bremsstrahlung"),
        "proton": at("dose_proton_trapped"),
    }


def spans_from_schedule(t, r_p, r_a, P, horizon_s: float, max_spans: int = 240) -> list[OrbitSpan]:
    """Pick up to ``max_spans`` orbits of a per-orbit schedule, each standing for the
    flight time around it, up to ``horizon_s`` (one year: escape ends the exposure)."""
    t = np.asarray(t, dtype=float)
    keep = t < horizon_s
    idx = np.flatnonzero(keep)
    if idx.size == 0:
        return []
    pick = np.unique(np.linspace(idx[0], idx[-1], min(max_spans, idx.size)).round().astype(int))
    end = np.minimum(t + np.asarray(P, dtype=float), horizon_s)
    edges = np.concatenate([[t[pick[0]]], 0.5 * (t[pick[1:]] + t[pick[:-1]]), [end[idx[-1]]]])
    return [
        OrbitSpan(float(t[k]), float(r_p[k]), float(r_a[k]), float(edges[j + 1] - edges[j])) for j, k in enumerate(pick)
    ]


def mission_dose(
    spans: list[OrbitSpan],
    incl: float,
    raan: float,
    epoch: str,
    depths_mil,
    electron_solar: str = "max",
    proton_solar: str = "min",
    per_orbit: int = 128,
    argp: float = 0.0,
) -> dict:
    """Trapped-particle dose behind each aluminium depth for a trajectory, rad.

    Returns ``dose_depth`` results plus the fluence spectra.
    """
    x, t, w = sample_positions(spans, incl, raan, argp, per_orbit=per_orbit)
    fe = trapped_flux(x, t, epoch, "e", electron_solar)
    fp = trapped_flux(x, t, epoch, "p", proton_solar)
    fluence_e = w @ fe
    fluence_p = w @ fp
    out = dose_depth(fluence_e, fluence_p, depths_mil)
    out["fluence_e"], out["fluence_p"] = fluence_e, fluence_p
    return out


def orbit_doses(
    r_p,
    r_a,
    incl,
    epoch: str,
    shield_mil: float,
    electron_solar="max",
    proton_solar="min",
    argp=0.0,
    per_orbit: int = 96,
) -> np.ndarray:
    """Trapped dose of one revolution for each apogee of ``r_a`` at perigee ``r_p``, rad."""
    r_a = np.asarray(r_a, dtype=float)
    spans = [
        OrbitSpan(0.0, float(r_p), float(ra), float(2 * np.pi * np.sqrt((0.5 * (r_p + ra)) ** 3 / MU_EARTH)))
        for ra in r_a
    ]
    x, t, w = sample_positions(spans, incl, 0.0, argp, per_orbit=per_orbit)
    fe = trapped_flux(x, t, epoch, "e", electron_solar)
    fp = trapped_flux(x, t, epoch, "p", proton_solar)
    out = np.empty(len(r_a))
    for j in range(len(r_a)):
        sl = slice(j * per_orbit, (j + 1) * per_orbit)
        out[j] = dose_depth(w[sl] @ fe[sl], w[sl] @ fp[sl], [shield_mil])["total"][0]
    return out


@dataclass(frozen=True)
class DoseSurrogate:
    """Smooth fit of the per-orbit dose: ``log D(r_a) = sum_j c_j exp(-((x - x_j)/w)^2 / 2)``,
    ``x = ln(r_a / r_p)``; D in rad. Used as an NLP objective, checked against the model."""

    r_p: float
    centers: tuple[float, ...]
    width: float
    coef: tuple[float, ...]
    max_log_error: float

    def __call__(self, r_a):
        x = np.log(np.asarray(r_a, dtype=float) / self.r_p)
        phi = np.exp(-0.5 * ((x[..., None] - np.asarray(self.centers)) / self.width) ** 2)
        return np.exp(phi @ np.asarray(self.coef))


def fit_dose_surrogate(r_p, r_a_max, doses_fn, n_grid: int = 28, n_centers: int = 14) -> DoseSurrogate:
    """Tabulate ``doses_fn(r_a)`` on a log grid of apogees and fit a :class:`DoseSurrogate`."""
    x = np.linspace(0.0, np.log(r_a_max / r_p), n_grid)
    d = np.maximum(doses_fn(r_p * np.exp(x)), 1e-12)
    centers = np.linspace(x[0], x[-1], n_centers)
    width = centers[1] - centers[0]
    phi = np.exp(-0.5 * ((x[:, None] - centers) / width) ** 2)
    y = np.log(d)
    coef = np.linalg.solve(phi.T @ phi + 1e-8 * np.eye(n_centers), phi.T @ y)
    err = float(np.max(np.abs(phi @ coef - y)))
    return DoseSurrogate(float(r_p), tuple(centers), float(width), tuple(coef), err)
