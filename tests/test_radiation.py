"""Total ionizing dose: the vectorized IRBEM call, SHIELDOSE-2 folding, and the ordering
of the escape approaches."""

from __future__ import annotations

import numpy as np
import pytest

from formulations.core import constants as K
from formulations.core.radiation import (
    AE8_AP8_MODEL,
    DEPTH_GRID_MIL,
    ENERGY_E_MEV,
    ENERGY_P_MEV,
    OrbitSpan,
    _earth_fixed_re,
    dose_depth,
    mission_dose,
    sample_positions,
    spans_from_schedule,
    trapped_flux,
)

RE = 6371.2e3
"""IRBEM's Earth radius, m."""

POINTS = np.array([[1.2 * RE, 0, 0.3 * RE], [3.0 * RE, 0.5 * RE, 0.0], [1.5 * RE, -0.2 * RE, 0.4 * RE]])
"""Inertial positions in the inner belt, the outer belt and between them, m."""


@pytest.mark.unit
def test_flux_lookup_matches_irbems_single_point_api():
    """AE8/AP8 at traced (B/B0, L), vectorized, equal IRBEM's own lookup point by point."""
    import spacepy.irbempy as ib

    from formulations.core.radiation import AE8_AP8_FIELD, ae8_ap8_flux, field_coordinates

    geo = _earth_fixed_re(POINTS, np.zeros(3), "2015-03-20")
    for (species, solar), model, energies in ((("e", "max"), 2, ENERGY_E_MEV), (("p", "min"), 3, ENERGY_P_MEV)):
        bbo, lm = field_coordinates(geo, "2015-03-20", AE8_AP8_FIELD[model])
        flux = ae8_ap8_flux(bbo, lm, model, energies)
        for k in range(len(geo)):
            for j in (5, 12):
                ref = ib.get_AEP8(float(energies[j]), [bbo[k], lm[k]], model=solar, fluxtype="diff", particles=species)
                assert flux[k, j] == pytest.approx(np.nan_to_num(ref), rel=1e-9)


def _fly_in_nasa_aeap1(geo_re, epoch: str, model: int, energies) -> np.ndarray:
    """IRBEM's ``fly_in_nasa_aeap1`` on GEO positions (Earth radii): it traces the field itself
    on every call (what spacepy's ``get_AEP8`` calls for one position at a time)."""
    from spacepy.irbempy import int4, irbemlib, real8

    from formulations.core.radiation import _NENE_MAX, _NTIME_MAX, _flux_table, _irbem_dates, _ptr

    nt, ne, n = _NTIME_MAX, _NENE_MAX, len(geo_re)
    year, doy, ut = _irbem_dates(epoch)
    xin = [np.zeros(nt) for _ in range(3)]
    for k in range(3):
        xin[k][:n] = geo_re[:, k]
    energy = np.zeros((2, ne), order="F")
    energy[0, : len(energies)] = energies
    flux = np.zeros(nt * ne)
    irbemlib.fly_in_nasa_aeap1(
        int4(n), int4(1), int4(model), int4(1), int4(len(energies)), _ptr(energy, (real8 * 2) * ne),
        _ptr(year, int4 * nt), _ptr(doy, int4 * nt), _ptr(ut, real8 * nt),
        *(_ptr(v, real8 * nt) for v in xin), _ptr(flux, (real8 * nt) * ne),
    )  # fmt: skip
    return _flux_table(flux, n, len(energies))


@pytest.mark.unit
def test_traced_flux_matches_irbems_fly_in_routine():
    """Against IRBEM's ``fly_in_nasa_aeap1``, which traces the field again for every call
    (ours traces once with ``make_lstar1`` and looks up both species): the same samples in
    and out of the belts, fluxes within 1e-4 (measured: 2.6e-5 at most)."""
    spans = [OrbitSpan(0.0, 6.9e6 + 3e5 * k, 6.9e6 + 3e6 * k, 8.64e4) for k in range(10)]
    x, t, _ = sample_positions(spans, np.radians(98), 0.0, per_orbit=64)
    x, t = np.concatenate([POINTS, x]), np.concatenate([np.zeros(3), t])
    geo = _earth_fixed_re(x, t, "2015-03-20")
    for (species, solar), model in AE8_AP8_MODEL.items():
        energies = ENERGY_E_MEV if species == "e" else ENERGY_P_MEV
        ours = trapped_flux(x, t, "2015-03-20", species, solar)
        ref = _fly_in_nasa_aeap1(geo, "2015-03-20", model, energies)
        assert np.array_equal(ours > 0, ref > 0)
        assert (ref[:, 8] > 0).sum() > 100  # the orbits cross the belt
        assert ours == pytest.approx(ref, rel=1e-4)


@pytest.mark.unit
def test_fluxes_at_the_same_samples_share_one_field_trace(monkeypatch):
    """The electron and proton fluxes of a dose, and its solar-cycle variants, trace the field
    once per field model: AE8MIN, AE8MAX and AP8MIN are mapped in one field, AP8MAX in another."""
    from spacepy.irbempy import irbemlib

    from formulations.core import radiation

    traced = []
    trace = irbemlib.make_lstar1
    monkeypatch.setattr(irbemlib, "make_lstar1", lambda *a: traced.append(a[2][4]) or trace(*a))
    monkeypatch.setattr(radiation, "_FIELD_CACHE", {})
    x = POINTS
    first = trapped_flux(x, np.zeros(3), "2015-03-20", "e", "max")
    for species, solar in (("p", "min"), ("e", "min"), ("e", "max")):
        trapped_flux(x, np.zeros(3), "2015-03-20", species, solar)
    assert traced == [2]
    trapped_flux(x, np.zeros(3), "2015-03-20", "p", "max")
    assert traced == [2, 3]
    # the same answer from the cache
    assert np.array_equal(trapped_flux(x, np.zeros(3), "2015-03-20", "e", "max"), first)
    trapped_flux(x * 1.01, np.zeros(3), "2015-03-20", "e", "max")
    assert traced == [2, 3, 2]


@pytest.mark.unit
def test_time_weights_sum_to_the_flight_time():
    spans = [OrbitSpan(0.0, 7e6, 7e6, 1000.0), OrbitSpan(1000.0, 7e6, 4e7, 5e4)]
    x, t, w = sample_positions(spans, np.radians(60), 0.3, per_orbit=32)
    assert w.sum() == pytest.approx(51000.0)
    r = np.linalg.norm(x, axis=1)
    assert r[:32] == pytest.approx(np.full(32, 7e6))
    assert r[32:].min() >= 7e6 * (1 - 1e-9) and r[32:].max() <= 4e7 * (1 + 1e-9)
    # Samples are dense near perigee, but their time weights put most of the time far out.
    # Uniform in eccentric anomaly: half the samples inside r < a, but less than half the time
    # (Kepler: the craft is fast there), so the brief perigee passage is densely sampled.
    a = 0.5 * (7e6 + 4e7)
    assert np.mean(r[32:] < a) == 0.5
    assert w[32:][r[32:] < a].sum() < 0.3 * w[32:].sum()
    sp = spans_from_schedule(np.arange(10) * 100.0, np.full(10, 7e6), np.full(10, 7e6), np.full(10, 100.0), 550.0, 4)
    assert sum(s.duration for s in sp) == pytest.approx(550.0)


@pytest.mark.unit
def test_shieldose_interpolation_matches_the_grid():
    fe = 1e10 * np.exp(-ENERGY_E_MEV / 0.5)
    fp = 1e8 * np.exp(-ENERGY_P_MEV / 30.0)
    on_grid = dose_depth(fe, fp, DEPTH_GRID_MIL[[5, 20, 30]])
    between = dose_depth(fe, fp, [np.sqrt(DEPTH_GRID_MIL[20] * DEPTH_GRID_MIL[21])])
    assert DEPTH_GRID_MIL[[5, 20, 30]] == pytest.approx(on_grid["depth_mil"])
    assert np.all(np.diff(on_grid["total"]) < 0)  # more shielding, less dose
    # Electrons are stopped by the shield, protons penetrate: electron dose falls faster.
    e, p = on_grid["electron"], on_grid["proton"]
    assert p.min() > 0 and e[0] / e[-1] > 10 * (p[0] / p[-1])
    d20, d21 = dose_depth(fe, fp, DEPTH_GRID_MIL[[20, 21]])["total"]
    assert d21 < between["total"][0] < d20


@pytest.mark.unit
def test_geostationary_year_is_in_the_known_range():
    """GEO behind ~6 mm of Al: of order 1 krad/yr (trapped electrons), AE8 max."""
    r = K.R_EARTH + 35786e3
    spans = [OrbitSpan(k * K.YEAR / 48, r, r, K.YEAR / 48) for k in range(48)]
    d = mission_dose(spans, 0.0, 0.0, "2015-03-20", [232.5])
    assert 0.3e3 < d["total"][0] < 5e3
    assert d["proton"][0] < 0.01 * d["total"][0]


@pytest.mark.solver
def test_perigee_approach_has_the_lowest_dose(catalog):
    from tests.test_escape import run

    doses = {
        n: run(catalog, n)[1].summary["dose_krad"]
        for n in ("escape-spiral-10w", "escape-spiral-25w-sso", "escape-perigee-28cells")
    }
    assert doses["escape-perigee-28cells"] < doses["escape-spiral-25w-sso"] < doses["escape-spiral-10w"]
