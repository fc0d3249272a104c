"""Figures of the report: each function takes numbers and returns a matplotlib figure.

The curves are computed with :mod:`formulations.core`, the same functions the studies
use; the scenario results are drawn on top of them.
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from formulations.core import constants as K  # noqa: E402
from formulations.core.eclipse import eclipse_duration, eclipse_fraction  # noqa: E402
from formulations.core.orbits import period  # noqa: E402
from formulations.core.propulsion import exhaust_velocity  # noqa: E402
from formulations.core.spiral import spiral, spiral_dv  # noqa: E402


def delta_v_vs_propellant(isp_s: float, dry_masses=(2.0, 2.5, 3.0, 3.5, 4.0), dv_escape=None):
    """Seed 000 Fig. 7a analogue: rocket-equation delta-V against propellant mass."""
    c = float(exhaust_velocity(isp_s))
    mp = np.linspace(0.0, 4.0, 200)
    fig, ax = plt.subplots(figsize=(6, 4))
    for md in dry_masses:
        ax.plot(mp, c * np.log((md + mp) / md) / 1e3, label=f"dry {md:g} kg")
    if dv_escape:
        ax.axhline(dv_escape / 1e3, color="k", ls="--", lw=0.8, label="500 km to SOI")
    ax.set_xlabel("propellant mass (kg)")
    ax.set_ylabel("delta-V (km/s)")
    ax.set_title(f"Delta-V vs propellant, Isp {isp_s:g} s")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return fig


def escape_time_vs_power(r0, m0, delta, isp_s, points: list[tuple[str, float, float]]):
    """Seed 000 Fig. 7b analogue: spiral escape time against thrust power.

    Args:
        points: (label, power W, escape days) of solved scenarios, drawn as markers.
    """
    p = np.linspace(3.0, 40.0, 100)
    days = [spiral(r0, K.R_SOI, m0, delta, pi, isp_s, samples=3).t_f / K.DAY for pi in p]
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(p, days, label=f"closed form, m0 {m0:g} kg")
    for label, pw, d in points:
        ax.plot(pw, d, "o", label=label)
    ax.set_xlabel("thrust power (W)")
    ax.set_ylabel("escape time (days)")
    ax.set_yscale("log")
    ax.set_title(f"Escape time from {(r0 - K.R_EARTH) / 1e3:.0f} km (dV {spiral_dv(r0, K.R_SOI) / 1e3:.2f} km/s)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    return fig


def eclipse_vs_altitude(beta_deg=0.0):
    """Seed 000 Fig. 8 analogue: eclipse fraction, period and duration against altitude."""
    h = np.logspace(np.log10(300e3), np.log10(925_000e3), 400)
    r = K.R_EARTH + h
    beta = np.radians(beta_deg)
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.6))
    axes[0].plot(h / 1e3, eclipse_fraction(r, beta) * 100)
    axes[0].set_ylabel("eclipse fraction (%)")
    axes[1].plot(h / 1e3, period(r) / 3600)
    axes[1].set_ylabel("orbital period (h)")
    axes[1].set_yscale("log")
    axes[2].plot(h / 1e3, eclipse_duration(r, beta) / 60)
    axes[2].set_ylabel("eclipse duration (min)")
    for ax in axes:
        ax.set_xscale("log")
        ax.set_xlabel("altitude (km)")
        ax.grid(alpha=0.3, which="both")
    fig.suptitle(f"Circular orbits, beta {beta_deg:g} deg, cylindrical shadow")
    fig.tight_layout()
    return fig


def schedule_history(results):
    """Altitude and mass against time for solved escape scenarios."""
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.8))
    for res in results:
        s = res.schedule
        t = np.asarray(s["t_s"]) / K.DAY
        axes[0].plot(t, (np.asarray(s["r_a_m"]) - K.R_EARTH) / 1e3, label=res.scenario)
        axes[1].plot(t, s["mass_kg"], label=res.scenario)
    axes[0].set_yscale("log")
    axes[0].set_ylabel("apogee altitude (km)")
    axes[1].set_ylabel("mass (kg)")
    for ax in axes:
        ax.set_xlabel("time (days)")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7)
    fig.tight_layout()
    return fig
