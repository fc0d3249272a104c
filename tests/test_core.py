"""The unit-free physics of formulations.core against independent calculations."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from formulations.core import constants as K
from formulations.core.eclipse import beta_no_eclipse, eclipse_duration, eclipse_fraction, radius_no_eclipse
from formulations.core.energy import degradation_factor, max_constant_power, storage_capacity
from formulations.core.link import fspl_db, max_distance, received_power_dbw
from formulations.core.maneuvers import edelbaum_plane_change, stage_payload, stage_payload_exact
from formulations.core.orbits import apogee_after_burn, circular_velocity, perigee_velocity, period
from formulations.core.propulsion import (
    ecr_resonance_field,
    exhaust_velocity,
    rocket_propellant,
    thrust,
    thruster_efficiency,
)
from formulations.core.spiral import per_orbit, spiral, spiral_dv

pytestmark = pytest.mark.unit
R0 = K.R_EARTH + 500e3


def test_spiral_dv_from_500km():
    assert spiral_dv(R0, K.R_SOI) == pytest.approx(6956.16, abs=0.05)


def test_spiral_matches_eq1_integrated_numerically():
    """Integrate Eq. 1 (dr/dt = 2 a sqrt(r^3/mu)) with mass loss and compare the closed form."""
    delta, p, isp, m0 = 1e-8, 10.0, 1010.0, 5.0
    sp = spiral(R0, K.R_SOI, m0, delta, p, isp)
    mdot, c = delta * p, K.G0 * isp

    def rhs(t, y):
        r, m = y
        a = mdot * c / m
        return [2 * a * np.sqrt(r**3 / K.MU_EARTH), -mdot]

    hit = lambda t, y: y[0] - K.R_SOI  # noqa: E731
    hit.terminal = True
    sol = solve_ivp(rhs, (0, 1e9), [R0, m0], events=hit, rtol=1e-10, atol=1e-6, method="DOP853")
    assert sol.t_events[0][0] == pytest.approx(sp.t_f, rel=1e-6)
    assert sol.y_events[0][0][1] == pytest.approx(sp.m_f, rel=1e-6)


def test_escape_time_scales_as_inverse_power_and_propellant_does_not_change():
    runs = {p: spiral(R0, K.R_SOI, 5.0, 1e-8, p, 1010) for p in (10, 20, 25)}
    assert runs[10].t_f / runs[20].t_f == pytest.approx(2.0, rel=1e-12)
    assert runs[10].t_f / runs[25].t_f == pytest.approx(2.5, rel=1e-12)
    assert runs[10].propellant == pytest.approx(runs[25].propellant, rel=1e-12)
    assert runs[10].orbits / runs[20].orbits == pytest.approx(2.0, rel=1e-6)


def test_orbit_count_converges_with_sampling():
    coarse = spiral(R0, K.R_SOI, 5.0, 1e-8, 10, 1010, samples=2001).orbits
    fine = spiral(R0, K.R_SOI, 5.0, 1e-8, 10, 1010, samples=40001).orbits
    assert coarse == pytest.approx(fine, rel=1e-5)
    rows = per_orbit(spiral(R0, K.R_SOI, 5.0, 1e-8, 10, 1010))
    assert rows["orbit"][-1] == int(np.floor(fine))
    assert np.all(np.diff(rows["t"]) > 0) and np.all(np.diff(rows["r"]) > 0)


def test_pointing_error_costs_propellant():
    a = spiral(R0, K.R_SOI, 5.0, 1e-8, 10, 1010)
    b = spiral(R0, K.R_SOI, 5.0, 1e-8, 10, 1010, pointing_error_rad=np.radians(10))
    assert b.propellant > a.propellant
    # Useful exhaust velocity is c cos(err) in the rocket equation.
    assert b.m_f == pytest.approx(5.0 * np.exp(-a.dv / (K.G0 * 1010 * np.cos(np.radians(10)))))


def test_eq7_apogee_root():
    r_p = R0
    v_p = circular_velocity(r_p) + 100.0
    r_a = apogee_after_burn(r_p, v_p)
    residual = r_a**2 * (v_p**2 / 2 - K.MU_EARTH / r_p) + r_a * K.MU_EARTH - (v_p * r_p) ** 2 / 2
    assert abs(residual) / (v_p * r_p) ** 2 < 1e-12
    assert perigee_velocity(r_p, r_a) == pytest.approx(v_p, rel=1e-12)
    assert apogee_after_burn(r_p, circular_velocity(r_p)) == pytest.approx(r_p, rel=1e-12)
    assert np.isinf(apogee_after_burn(r_p, np.sqrt(2 * K.MU_EARTH / r_p) * 1.001))


def test_eclipse_geometry():
    # Beta 0: asin(R/r)/pi (seed 000 Sec IV.B).
    assert eclipse_fraction(R0) == pytest.approx(np.arcsin(K.R_EARTH / R0) / np.pi)
    thr = beta_no_eclipse(R0)
    assert np.degrees(thr) == pytest.approx(68.0, abs=0.05)
    assert eclipse_fraction(R0, thr + 1e-6) == 0.0 and eclipse_fraction(R0, thr - 1e-3) > 0
    assert radius_no_eclipse(thr) == pytest.approx(R0)
    assert eclipse_duration(R0) == pytest.approx(eclipse_fraction(R0) * period(R0))


def test_eclipse_fraction_against_sampled_orbit():
    """Count shadowed points of a sampled circular orbit under a cylindrical shadow."""
    r, beta = 8000e3, np.radians(30)
    u = np.linspace(0, 2 * np.pi, 200001)[:-1]
    sun = np.array([np.cos(beta), 0.0, np.sin(beta)])  # Sun direction, orbit in the x-y plane
    pos = r * np.stack([np.cos(u), np.sin(u), np.zeros_like(u)], axis=1)
    along = pos @ sun
    perp = np.linalg.norm(pos - np.outer(along, sun), axis=1)
    shadow = (along < 0) & (perp < K.R_EARTH)
    assert shadow.mean() == pytest.approx(eclipse_fraction(r, beta), abs=2e-5)


def test_battery_degradation_reading_of_eq11():
    assert degradation_factor(0, 2735.2e3, 6e-4, 64.8e3) == pytest.approx(1.0)
    c = 701
    expected = (2735.2 * np.exp(-6e-4 * c) + 64.8) / 2800.0
    assert degradation_factor(c, 2735.2e3, 6e-4, 64.8e3) == pytest.approx(expected)
    assert storage_capacity(c, 28, 15 * K.WH, 2735.2e3, 6e-4, 64.8e3) == pytest.approx(28 * 15 * K.WH * expected)
    assert storage_capacity(5000, 10, 1000.0) == pytest.approx(10_000.0)  # no degradation data


def test_max_constant_power():
    period_s, t_e = 5677.0, 2146.0
    p = max_constant_power(1e9, 30.0, 3.0, period_s - t_e, t_e, 300.0)
    assert p == pytest.approx(30 * (period_s - t_e) / period_s - 3)  # Eq. 8 binds
    p = max_constant_power(20e3, 30.0, 3.0, period_s - t_e, t_e, 300.0)
    assert p == pytest.approx(20e3 / t_e - 3)  # Eq. 10 binds


def test_propulsion_relations():
    assert exhaust_velocity(1010) == pytest.approx(9904.7165)
    assert thrust(1e-8, 10, 1010) == pytest.approx(0.99047e-3, rel=1e-4)
    assert thruster_efficiency(1e-3, 1e-7, 30) == pytest.approx(1 / 6)
    assert rocket_propellant(6.5, 1620, 9806.65) == pytest.approx(6.5 * (1 - np.exp(-1620 / 9806.65)))
    assert ecr_resonance_field(2.45e9) * 1e4 == pytest.approx(875.2, abs=0.1)


def test_link_budget_inverts():
    d = max_distance(10, 0, 0, -160, 5, 1575.42e6)
    assert received_power_dbw(10, 0, 0, d, 1575.42e6) == pytest.approx(-155.0)
    assert fspl_db(d, 1575.42e6) == pytest.approx(165.0)


def test_edelbaum_and_stage():
    assert edelbaum_plane_change(1.0, np.radians(60)) == pytest.approx(np.sqrt(2 - 2 * np.cos(np.pi / 3 * np.pi / 2)))
    # Small changes: dV ~ V0 (pi/2) di.
    assert edelbaum_plane_change(1000.0, 1e-4) == pytest.approx(1000 * np.pi / 2 * 1e-4, rel=1e-6)
    assert stage_payload(160, 1200, 300, 0.2, 9.8) > stage_payload_exact(160, 1200, 300, 0.2, 9.8)


@pytest.mark.unit
def test_cycles_until_inverts_eq11():
    from formulations.core.energy import cycles_until, degradation_factor

    A, B, C = 2735.2e3, 6e-4, 64.8e3
    c = np.array([0.0, 10.0, 1000.0, 4000.0])
    assert np.allclose(cycles_until(degradation_factor(c, A, B, C), A, B, C), c, atol=1e-6)
    floor = C / (A + C)
    assert np.isinf(cycles_until(floor, A, B, C)) and cycles_until(1.0, A, B, C) == 0.0
