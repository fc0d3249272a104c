"""The inertial frame of a transfer's arrival plane and the departure months of each Walker
plane (formulations.core.plane_phasing)."""

import math

import numpy as np
import pytest

from formulations.core import pbrfbp as P
from formulations.core import plane_phasing as pp

pytestmark = pytest.mark.unit

SYNODIC_MONTH_D = 29.530589  # mean synodic month, days (Astronomical Almanac)
SIDEREAL_MONTH_D = 27.321662  # mean sidereal month, days


def test_month_shift_is_the_moons_extra_turn_in_a_synodic_month():
    # the frame turns once per sidereal month: in a synodic month it turns T_syn / T_sid
    # revolutions, so the same transfer a month later arrives this much further round
    real = 2 * math.pi * (SYNODIC_MONTH_D / SIDEREAL_MONTH_D - 1)
    assert math.degrees(pp.MONTH_RAAN_SHIFT_RAD) == pytest.approx(math.degrees(real), abs=0.05)
    assert pp.SYNODIC_MONTH_TU * P.TU / 86400 == pytest.approx(SYNODIC_MONTH_D, abs=0.01)


def test_the_sun_keeps_its_inertial_longitude_whatever_the_departure():
    # Eq. 3's Sun is at synodic angle omega_s t + phi0 at t after departure; two departures
    # with different Sun phases, seen at one calendar instant, must see one Sun
    def sun_inertial(phi0, t):
        return (P.WS * t + phi0 + pp.frame_longitude(phi0, t)) % (2 * math.pi)

    calendar = 12.3  # TU after an instant of Sun phase zero
    phases = [0.0, 0.7, 2.9, -1.4]
    seen = [sun_inertial(phi0, calendar - phi0 / P.WS) for phi0 in phases]
    assert np.ptp(seen) < 1e-12
    # and it goes round once a year (the Sun's inertial rate is 1 + omega_s)
    year_d = 2 * math.pi / (1 + P.WS) * P.TU / 86400
    assert year_d == pytest.approx(365.25, rel=0.01)


def test_inertial_raan_of_one_transfer_a_month_later():
    raan0 = pp.inertial_raan(0.3, 1.1, 35.0)
    later = pp.inertial_raan(0.3, 1.1, 35.0 + pp.SYNODIC_MONTH_TU)  # the same arc one month on
    assert (later - raan0) % (2 * math.pi) == pytest.approx(pp.MONTH_RAAN_SHIFT_RAD, abs=1e-12)


@pytest.mark.parametrize("inclination_deg,d_raan_deg", [(60, 3.57), (60, 120), (30, 45), (90, 10)])
def test_plane_angle_is_the_angle_between_the_normals(inclination_deg, d_raan_deg):
    i, d = math.radians(inclination_deg), math.radians(d_raan_deg)
    n1, n2 = P.orbit_normal(i, 0.4), P.orbit_normal(i, 0.4 + d)
    assert float(pp.plane_angle(i, d)) == pytest.approx(math.acos(np.dot(n1, n2)), abs=1e-12)


@pytest.mark.parametrize("planes", [1, 2, 3, 4, 6])
def test_plane_schedule_puts_every_plane_within_half_a_month_shift(planes):
    rows = pp.plane_schedule(planes, 12)
    assert [r["plane"] for r in rows] == list(range(1, planes + 1))
    left = np.array([r["raan_left_rad"] for r in rows])
    # each plane flies the transfer `month` months on, plus the residual, and lands in its
    # place with the constellation turned as a whole by one common angle
    placed = np.array([r["month"] * pp.MONTH_RAAN_SHIFT_RAD + r["raan_left_rad"] for r in rows])
    offsets = [(placed[k] - placed[0] - 2 * math.pi * k / planes) % (2 * math.pi) for k in range(planes)]
    assert np.allclose(np.minimum(offsets, 2 * math.pi - np.array(offsets)), 0.0, atol=1e-12)
    assert np.abs(left).max() <= pp.MONTH_RAAN_SHIFT_RAD / 2 + 1e-12
    assert all(0 <= r["month"] <= 12 for r in rows)
    if planes == 1:
        assert left[0] == 0.0


def test_three_planes_are_four_months_apart_and_within_3_6_deg():
    rows = pp.plane_schedule(3, 12)
    assert [r["month"] for r in rows] == [0, 4, 8]
    assert math.degrees(max(abs(r["raan_left_rad"]) for r in rows)) == pytest.approx(3.57, abs=0.01)
    # with no wait allowed every plane but the first is left a whole plane spacing away
    assert max(abs(r["raan_left_rad"]) for r in pp.plane_schedule(3, 0)) == pytest.approx(2 * math.pi / 3)


def test_plane_schedule_rejects_nonsense():
    with pytest.raises(ValueError):
        pp.plane_schedule(0, 12)
