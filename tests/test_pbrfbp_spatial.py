"""The spatial bicircular problem (the first part of the spatial transfer): in the plane it
is the planar problem term for term, and out of it it agrees with an independent propagation
in the Earth-Moon barycentric frame that does not rotate."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from formulations.core import pbrfbp as P


@pytest.mark.unit
def test_in_the_plane_the_spatial_problem_is_the_planar_one():
    rng = np.random.default_rng(3)
    for _ in range(20):
        x, y, vx, vy = rng.uniform(-1.2, 1.2, 4)
        t, phi0, th = rng.uniform(0, 6, 3)
        planar = P.rhs(t, np.array([x, y, vx, vy, 3.0]), phi0, 0.7, th, 1e-3, 1100.0)
        spatial = P.rhs_spatial(t, np.array([x, y, 0.0, vx, vy, 0.0, 3.0]), phi0, 0.7, th, 0.0, 1e-3, 1100.0)
        assert np.array_equal(spatial[[0, 1, 3, 4, 6]], planar) and spatial[2] == spatial[5] == 0.0
    # the planar gradient is the same function, without z
    assert P.accel_gravity(0.3, 0.4, 1.0, 0.5) == P.accel_gravity(0.3, 0.4, 1.0, 0.5, z=0.0)[:2]


def _inertial_rhs(t, s, phi0):
    """The same bodies in the Earth-Moon barycentric frame that does not rotate (scaled
    units): Earth and Moon on their circle at unit rate, the Sun at rate WS + 1 and distance
    RHO, and the frame's own acceleration towards the Sun (the indirect term)."""
    r, v = s[:3], s[3:]
    e = -P.MU * np.array([np.cos(t), np.sin(t), 0.0])
    m = (1 - P.MU) * np.array([np.cos(t), np.sin(t), 0.0])
    a_s = (P.WS + 1) * t + phi0
    sun = P.RHO * np.array([np.cos(a_s), np.sin(a_s), 0.0])
    acc = np.zeros(3)
    for mass, body in ((1 - P.MU, e), (P.MU, m), (P.MS, sun)):
        d = r - body
        acc -= mass * d / np.linalg.norm(d) ** 3
    acc -= P.MS * sun / P.RHO**3
    return np.concatenate([v, acc])


def _to_inertial(t, s):
    c, sn = np.cos(t), np.sin(t)
    rot = np.array([[c, -sn, 0.0], [sn, c, 0.0], [0.0, 0.0, 1.0]])
    r = rot @ s[:3]
    v = rot @ (s[3:6] + np.cross([0.0, 0.0, 1.0], s[:3]))
    return np.concatenate([r, v])


@pytest.mark.unit
def test_out_of_the_plane_it_agrees_with_an_independent_inertial_propagation():
    """A ballistic arc from 1.3 DU above the Earth-Moon plane's GEO-like orbit out towards the
    Moon, 3 TU (13 days), flown in the synodic frame by rhs_spatial and in the non-rotating
    frame by Newton's law: the two states agree to 1e-9 DU and DU/TU."""
    phi0 = 0.8
    s0 = np.array([0.05, 0.08, 0.04, -1.6, 1.1, 0.35, 3.0])
    syn = solve_ivp(lambda t, s: P.rhs_spatial(t, s, phi0), (0, 3.0), s0, method="DOP853", rtol=1e-12, atol=1e-13)
    inert = solve_ivp(
        _inertial_rhs, (0, 3.0), _to_inertial(0.0, s0[:6]), args=(phi0,), method="DOP853", rtol=1e-12, atol=1e-13
    )
    got = _to_inertial(3.0, syn.y[:6, -1])
    assert abs(syn.y[2, -1]) > 0.01  # the arc leaves the plane
    np.testing.assert_allclose(got, inert.y[:, -1], atol=1e-9)


def _circular(r, inc, raan, u):
    """A state (synodic frame) on the circular Moon-centred orbit of radius r (DU),
    inclination and RAAN (rad) at argument of latitude u."""
    p = np.array([np.cos(raan), np.sin(raan), 0.0])
    q = np.array([-np.cos(inc) * np.sin(raan), np.cos(inc) * np.cos(raan), np.sin(inc)])
    d = r * (np.cos(u) * p + np.sin(u) * q)
    w = np.sqrt(P.MU / r) * (-np.sin(u) * p + np.cos(u) * q)
    pos = d + np.array([1 - P.MU, 0.0, 0.0])
    vel = w - np.cross([0.0, 0.0, 1.0], d)  # seen from the rotating frame
    return np.concatenate([pos, vel])


@pytest.mark.unit
def test_a_target_plane_is_read_back_and_its_plane_change_is_edelbaums():
    """A state on a circular orbit of given inclination and RAAN reads back as that plane;
    in it no plane change is left, 30 deg away it is Edelbaum's on 30 deg; in the Earth-Moon
    plane the Moon-relative state is the planar one."""
    from formulations.core.maneuvers import edelbaum_plane_change

    r = 4000e3 / P.DU
    for inc, raan in ((np.radians(60), np.radians(40)), (np.radians(20), np.radians(250)), (np.radians(89), 0.3)):
        s = _circular(r, inc, raan, 1.1)
        got = P.lunar_plane(s)
        assert got[0] == pytest.approx(inc, abs=1e-12) and got[1] == pytest.approx(raan, abs=1e-12)
        assert P.plane_change_left(s, inc, raan) == pytest.approx(0.0, abs=1e-4)
        v_c = np.sqrt(P.MU / r) * P.VU
        want = float(edelbaum_plane_change(v_c, np.radians(30)))
        assert P.plane_change_left(s, inc - np.radians(30), raan) == pytest.approx(want, rel=1e-9)
    planar = _circular(r, 0.0, 0.0, 0.7)
    d, w = P.moon_relative_spatial(planar)
    dx, dy, wx, wy, r2, _ = P.moon_relative(planar[[0, 1, 3, 4]])
    assert np.allclose([dx, dy, wx, wy], [d[0], d[1], w[0], w[1]], atol=1e-15) and d[2] == w[2] == 0.0
    assert P.lunar_plane(planar)[0] == pytest.approx(0.0, abs=1e-12)
