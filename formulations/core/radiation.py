"""Total ionizing dose along a trajectory (seed 000 Sec III.E, Table 4).

The chain SPENVIS uses, with IRBEM through spacepy (offline):

1. trapped electron and proton differential fluxes from AE8 and AP8 at sampled
   positions (IGRF field, so the South Atlantic Anomaly is in), cm^-2 s^-1 MeV^-1;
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


def trapped_flux(x_eci_m, t_s, epoch: str, species: str, solar: str = "max") -> np.ndarray:
    """AE8/AP8 differential flux at the samples, shape (n, n_energies), cm^-2 s^-1 MeV^-1.

    Args:
        species: ``e`` (AE8, ``ENERGY_E_MEV``) or ``p`` (AP8, ``ENERGY_P_MEV``).
        solar: ``max`` or ``min``, the solar-cycle version of the model.
    Points outside the model (beyond the belts) get zero flux.
    """
    import spacepy.coordinates as spc
    import spacepy.time as spt
    from spacepy.irbempy import int4, irbemlib, prep_ctypes, prep_irbem, real8

    energies = ENERGY_E_MEV if species == "e" else ENERGY_P_MEV
    which = {("e", "min"): 1, ("e", "max"): 2, ("p", "min"): 3, ("p", "max"): 4}[(species, solar)]
    theta = _gmst(epoch, t_s)
    c, s = np.cos(theta), np.sin(theta)
    x = np.asarray(x_eci_m, dtype=float)
    geo = np.stack([c * x[:, 0] + s * x[:, 1], -s * x[:, 0] + c * x[:, 1], x[:, 2]], axis=1) / (RE_IRBEM_KM * 1e3)
    out = np.zeros((len(geo), len(energies)))
    stamp = f"{epoch}T00:00:00"
    chunk = 50_000
    for lo in range(0, len(geo), chunk):
        g = geo[lo : lo + chunk]
        n = len(g)
        coords = spc.Coords(g, "GEO", "car", use_irbem=True)
        coords.ticks = spt.Ticktock([stamp] * n, "ISO")  # field epoch: the mission start
        omni = {
            k: [0] * n
            for k in (
                "Kp",
                "Dst",
                "dens",
                "velo",
                "Pdyn",
                "ByIMF",
                "BzIMF",
                "G1",
                "G2",
                "G3",
                "W1",
                "W2",
                "W3",
                "W4",
                "W5",
                "W6",
            )
        }
        d = prep_irbem(ticks=coords.ticks, loci=coords, omnivals=omni)
        dc = prep_ctypes(d)
        ne_max, nt_max = d["nalp_max"], d["ntime_max"]
        E = np.zeros((2, ne_max), order="F")
        E[0, : len(energies)] = energies
        flux = np.zeros(nt_max * ne_max)
        irbemlib.fly_in_nasa_aeap1(
            int4(n),
            dc["sysaxes"],
            int4(which),
            int4(1),
            int4(len(energies)),
            E.ctypes.data_as(ctypes.POINTER((real8 * 2) * ne_max)),
            dc["iyearsat"],
            dc["idoysat"],
            dc["utsat"],
            dc["xin1"],
            dc["xin2"],
            dc["xin3"],
            flux.ctypes.data_as(ctypes.POINTER((real8 * nt_max) * ne_max)),
        )
        f = flux.reshape(ne_max, nt_max)[: len(energies), :n].T  # Fortran order: [energy, point]
        out[lo : lo + n] = np.where((f > 0) & np.isfinite(f) & (f < 1e30), f, 0.0)
    return out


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
