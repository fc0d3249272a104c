"""Physical constants in SI, with their sources.

Seed 000 is Spangelo & Longmier 2015; seed 002 is Wijnen et al. 2017.
"""

G0 = 9.80665
"""Standard gravity, m/s^2 (the ``g`` of Eq. 3, seed 000)."""

MU_EARTH = 3.986004418e14
"""Earth's gravitational parameter, m^3/s^2 (IERS/WGS-84)."""

R_EARTH = 6378.137e3
"""Earth's equatorial radius, m (WGS-84); altitudes are measured from it."""

J2_EARTH = 1.08262668e-3
"""Earth's J2 (WGS-84, unnormalized), for nodal precession."""

R_SOI = 925_000e3
"""Earth sphere-of-influence radius used as the escape target, m (seed 000 Sec V.A)."""

AU = 1.495978707e11
"""Astronomical unit, m."""

DAY = 86400.0
"""Seconds per day."""

YEAR = 365.25 * DAY
"""Julian year, s."""

C_LIGHT = 299_792_458.0
"""Speed of light, m/s."""

MU_MOON = 4.9028e12
"""Moon's gravitational parameter, m^3/s^2 (GRAIL, GL0660B)."""

R_MOON = 1737.4e3
"""Mean lunar radius, m (IAU)."""

E_CHARGE = 1.602176634e-19
"""Elementary charge, C."""

M_ELECTRON = 9.1093837015e-31
"""Electron mass, kg."""

WH = 3600.0
"""Joules per watt-hour."""

# Planar bicircular restricted four-body problem, Earth-Moon synodic frame (seed 002 Sec 3.2).
PBRFBP_MU = 1.21506683e-2
"""Earth-Moon mass parameter, - (seed 002 Sec 3.2)."""
PBRFBP_MS = 3.28900541e5
"""Scaled Sun mass, - (in Earth+Moon masses)."""
PBRFBP_RHO = 3.88811143e2
"""Scaled Sun-(Earth+Moon) distance, DU."""
PBRFBP_WS = -9.25195985e-1
"""Scaled angular velocity of the Sun in the synodic frame, 1/TU."""
DU = 3.844e8
"""Distance unit, m: the Earth-Moon distance."""
TU_DAYS = 4.348
"""Time unit as printed, days: the Earth-Moon period over 2 pi."""
MU_EARTH_MOON = MU_EARTH + MU_MOON
"""G (M_Earth + M_Moon), m^3/s^2."""
