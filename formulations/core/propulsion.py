"""Electric-propulsion relations (seed 000 Sec III.A, seed 002 Sec 2.3). SI units."""

from __future__ import annotations

import numpy as np

from formulations.core.constants import G0


def exhaust_velocity(isp_s):
    """Exhaust velocity ``V_ex = g0 Isp``, m/s (Eq. 3 of seed 000).

    Args:
        isp_s: specific impulse, s.
    """
    return G0 * np.asarray(isp_s, dtype=float)


def mass_flow(delta, p):
    """Propellant mass flow ``mdot = delta p``, kg/s (Eq. 4 of seed 000).

    Args:
        delta: mass flow per input power, kg/J (kg s^-1 W^-1).
        p: thrust power, W.
    """
    return np.asarray(delta, dtype=float) * np.asarray(p, dtype=float)


def thrust(delta, p, isp_s):
    """Thrust ``T = mdot V_ex``, N (Eqs. 2-4 of seed 000)."""
    return mass_flow(delta, p) * exhaust_velocity(isp_s)


def thrust_to_power(delta, isp_s):
    """Thrust-to-power ratio ``T/p = delta g0 Isp``, N/W."""
    return np.asarray(delta, dtype=float) * exhaust_velocity(isp_s)


def acceleration(delta, p, isp_s, m, pointing_error_rad=0.0):
    """Useful (along-track) acceleration ``a = mdot V_ex cos(err) / m``, m/s^2.

    Eq. 2 of seed 000 with a thrust pointing error counted as a cosine loss (Sec. VI).

    Args:
        m: spacecraft mass, kg.
        pointing_error_rad: angle between the ideal and the actual thrust vector, rad.
    """
    return thrust(delta, p, isp_s) * np.cos(pointing_error_rad) / np.asarray(m, dtype=float)


def thruster_efficiency(thrust_N, mdot_kg_s, power_W):
    """Thruster (jet) efficiency ``eta_T = T^2 / (2 mdot P_in)``, - (Eq. 1 of seed 002)."""
    return np.asarray(thrust_N, dtype=float) ** 2 / (2.0 * np.asarray(mdot_kg_s) * np.asarray(power_W))


ECR_EFFICIENCIES = {
    "now (ONERA ECRA)": (0.62, 0.38, 0.83),
    "projected": (0.90, 0.50, 0.83),
}
"""Mass, energy and divergence efficiencies (eta_M, eta_E, eta_D) of the ECR thruster, as
measured on ONERA's ECRA and as projected: seed 002 Sec 2.3, the inputs of its Eq. 2."""


def efficiency_decomposition(eta_m, eta_e, eta_d):
    """Thruster efficiency from mass, energy and divergence efficiencies,
    ``eta_T = eta_M eta_E eta_D^2``, - (Eq. 2 of seed 002)."""
    return eta_m * eta_e * eta_d**2


def rocket_propellant(m0, dv, v_ex):
    """Propellant for a delta-V from initial mass ``m0`` (Tsiolkovsky), kg."""
    return np.asarray(m0, dtype=float) * (1.0 - np.exp(-np.asarray(dv, dtype=float) / v_ex))


def rocket_dv(m0, mf, v_ex):
    """Delta-V from mass ``m0`` to ``mf`` (Tsiolkovsky), m/s."""
    return v_ex * np.log(np.asarray(m0, dtype=float) / np.asarray(mf, dtype=float))


def ecr_resonance_field(frequency_hz):
    """Magnetic field for electron cyclotron resonance at a microwave frequency, T.

    ``Omega_e = e B / m_e = 2 pi f``, so ``B = 2 pi f m_e / e`` (seed 002 Sec 2.1.1).
    """
    from formulations.core.constants import E_CHARGE, M_ELECTRON

    return 2.0 * np.pi * np.asarray(frequency_hz, dtype=float) * M_ELECTRON / E_CHARGE


def margined_load(m_dry, dv_margined, v_ex, residual=0.0):
    """Propellant loaded on a dry mass, kg: the rocket-equation need on the margined
    delta-V, carried with its residuals (a fraction ``residual`` of the need, unusable and
    so flown all the way): ``need = m_dry (e^x - 1) / (1 - r (e^x - 1))``, ``x = dV / v_ex``,
    loaded ``need (1 + r)``."""
    k = np.expm1(np.asarray(dv_margined, dtype=float) / v_ex)
    return m_dry * k * (1.0 + residual) / (1.0 - residual * k)


def required_load(m_dry, used_fraction, residual=0.0):
    """Least load, kg, whose usable part covers a flight that burns ``used_fraction`` of
    its wet mass: ``L / (1 + r) >= (m_dry + L) f``, so ``L = m_dry f / (1/(1 + r) - f)``
    (inf when no load suffices). The fraction does not depend on the load when the
    delta-V does not (impulsive perigee burns; a spiral to within its orbit steps)."""
    f = np.asarray(used_fraction, dtype=float)
    room = 1.0 / (1.0 + residual) - f
    with np.errstate(divide="ignore"):
        return np.where(room > 0, m_dry * f / np.where(room > 0, room, 1.0), np.inf)


def margined_dv(dv, fraction=0.0, least=0.0, extra=0.0):
    """The delta-V a propellant load is sized for, m/s: ``dv`` plus the larger of
    ``fraction dv`` and ``least`` (a margin of the standard, margins.csv), plus ``extra dv``."""
    dv = np.asarray(dv, dtype=float)
    return dv + np.maximum(fraction * dv, least) + extra * dv
