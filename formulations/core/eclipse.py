"""Eclipse geometry for circular orbits about the Earth (seed 000 Sec IV.B).

Cylindrical shadow of radius R_E along the anti-Sun line: at altitudes up to the SOI
(0.9 million km) the Earth's umbra (about 1.4 million km long) is nearly a cylinder
there, so this is the paper's worst-case geometry; the penumbra is counted as sun.
"""

from __future__ import annotations

import numpy as np

from formulations.core.constants import MU_EARTH, R_EARTH
from formulations.core.orbits import period


def eclipse_fraction(r, beta_rad=0.0, R=R_EARTH):
    """Fraction of a circular orbit spent in the cylindrical shadow, -.

    ``f = (1/pi) acos( sqrt(r^2 - R^2) / (r cos beta) )`` while ``|sin beta| < R/r``,
    else 0. At beta = 0 this is ``asin(R/r)/pi`` (seed 000 Sec IV.B, Fig. 8b).

    Args:
        r: orbit radius, m.
        beta_rad: angle between the orbit plane and the Sun line, rad.
    """
    r = np.asarray(r, dtype=float)
    cb = np.cos(np.asarray(beta_rad, dtype=float))
    arg = np.sqrt(np.maximum(r**2 - R**2, 0.0)) / np.maximum(r * cb, 1e-300)
    return np.where(arg < 1.0, np.arccos(np.clip(arg, -1.0, 1.0)) / np.pi, 0.0)


def eclipse_duration(r, beta_rad=0.0, mu=MU_EARTH, R=R_EARTH):
    """Time in shadow per circular orbit, s (Fig. 8c of seed 000)."""
    return eclipse_fraction(r, beta_rad, R) * period(r, mu)


def beta_no_eclipse(r, R=R_EARTH):
    """Beta angle above which a circular orbit of radius r sees no eclipse, rad: asin(R/r)."""
    return np.arcsin(np.minimum(R / np.asarray(r, dtype=float), 1.0))


def radius_no_eclipse(beta_rad, R=R_EARTH):
    """Smallest circular radius with no eclipse at beta, m: ``R / |sin beta|`` (inf at beta 0)."""
    s = np.abs(np.sin(np.asarray(beta_rad, dtype=float)))
    with np.errstate(divide="ignore"):
        return np.where(s > 0, R / np.where(s > 0, s, 1.0), np.inf)
