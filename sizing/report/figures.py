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


def battery_limited_power(results):
    """Seed 000 Fig. 11 analogue: constant-thrust power each orbit and what limits it."""
    from formulations.core.spiral import LIMITS

    fig, axes = plt.subplots(1, len(results), figsize=(5.5 * len(results), 3.8), squeeze=False)
    for ax, res in zip(axes[0], results):
        run = res.artifacts["run"]
        t = run["t"] / K.YEAR
        for i, name in enumerate(LIMITS):
            sel = run["limit"] == i
            if sel.any():
                ax.plot(t[sel], run["p"][sel], ".", ms=2, label=f"limited by {name}")
        ax.set_title(f"{res.scenario}: {res.summary['escape_years']:.2f} yr")
        ax.set_xlabel("time (years)")
        ax.set_ylabel("thrust power (W)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, markerscale=4)
    fig.tight_layout()
    return fig


def battery_trade(rows, volume_limit_U=None):
    """Seed 000 Fig. 13 analogue: escape time against battery volume; hollow = infeasible."""
    fig, ax = plt.subplots(figsize=(6.5, 4.2))
    for i, case in enumerate(dict.fromkeys(r["case"] for r in rows)):
        pts = [r for r in rows if r["case"] == case and r["escape_days"] is not None]
        x = [r["storage_volume_U"] for r in pts]
        y = [r["escape_days"] for r in pts]
        color = f"C{i}"
        ax.plot(x, y, "-", color=color, label=case)
        for r in pts:
            ax.plot(
                r["storage_volume_U"],
                r["escape_days"],
                "o",
                color=color,
                mfc=color if r["status"] == "optimal" else "white",
            )
    if volume_limit_U:
        ax.axvline(volume_limit_U, color="k", ls=":", lw=0.8, label="volume left in a 3U for cells")
    ax.set_xlabel("extra battery volume (U)")
    ax.set_ylabel("minimum escape time (days)")
    ax.set_title("Perigee thrusting: escape time vs battery size (hollow: budget or energy infeasible)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return fig


def burn_profiles(rows, x="maneuver"):
    """Seed 000 Figs. 14-15 analogues: burn duration and thrust energy per burn."""
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.8))
    for r in rows:
        sol = r["result"].artifacts.get("perigee")
        if sol is None:
            continue
        s = sol.solution
        xs = np.arange(1, len(s["tau"]) + 1) if x == "maneuver" else s["t"] / K.DAY
        axes[0].plot(xs, s["tau"] / 60, lw=0.8, label=f"{r['cells']} cells")
        axes[1].plot(xs, s["p"] * s["tau"] / 3600, lw=0.8, label=f"{r['cells']} cells")
    axes[0].set_ylabel("burn duration (min)")
    axes[1].set_ylabel("thrust energy (W h)")
    for ax in axes:
        ax.set_xlabel("maneuver number" if x == "maneuver" else "time (days)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    return fig


def perigee_history(res):
    """Seed 000 Figs. 16 and 9 analogues: apogee, perigee speed, period, mass and delta-V."""
    sol = res.artifacts["perigee"].solution
    prob = res.artifacts["problem"]
    t = sol["t"] / K.DAY
    fig, axes = plt.subplots(2, 2, figsize=(11, 7))
    axes[0, 0].plot(t, (sol["r_a"] - K.R_EARTH) / 1e3)
    axes[0, 0].set_yscale("log")
    axes[0, 0].set_ylabel("apogee altitude (km)")
    axes[0, 1].plot(t, sol["v_p"] / 1e3)
    axes[0, 1].set_ylabel("perigee speed (km/s)")
    axes[1, 0].plot(t, sol["P"] / 3600)
    axes[1, 0].set_yscale("log")
    axes[1, 0].set_ylabel("orbital period (h)")
    ax = axes[1, 1]
    ax.plot(t, sol["m"], label="mass (kg)")
    ax.set_ylabel("mass (kg)")
    ax2 = ax.twinx()
    ax2.plot(
        t,
        (sol["v_p"] - sol["v_p"][0] + (sol["v_p"][0] - np.sqrt(K.MU_EARTH / prob.r_p))) / 1e3,
        color="C1",
        label="cumulative delta-V",
    )
    ax2.set_ylabel("cumulative delta-V (km/s)")
    for a in axes.flat:
        a.set_xlabel("time (days)")
        a.grid(alpha=0.3, which="both")
    fig.suptitle(f"{res.scenario}: {res.summary['orbits']} burns, {res.summary['escape_days']:.1f} days")
    fig.tight_layout()
    return fig


def no_eclipse_vs_beta(m0, delta, isp_s, powers=(10, 20, 25), r0=K.R_EARTH + 500e3):
    """Seed 000 Fig. 10 analogue: altitude above which a circular orbit sees no eclipse,
    and the constant-thrust time to get there, against beta."""
    from formulations.core.eclipse import radius_no_eclipse

    beta = np.radians(np.linspace(5, 89.5, 200))
    r = np.maximum(radius_no_eclipse(beta), r0)
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.8))
    axes[0].plot(np.degrees(beta), (r - K.R_EARTH) / 1e3)
    axes[0].set_yscale("log")
    axes[0].set_ylabel("altitude without eclipses (km)")
    for p in powers:
        days = [spiral(r0, ri, m0, delta, p, isp_s, samples=3).t_f / K.DAY if ri > r0 else 0.0 for ri in r]
        axes[1].plot(np.degrees(beta), days, label=f"{p} W")
    axes[1].set_yscale("log")
    axes[1].set_ylabel(f"time to get there from 500 km (days, m0 {m0:g} kg)")
    axes[1].legend(fontsize=8)
    for ax in axes:
        ax.set_xlabel("beta (deg)")
        ax.grid(alpha=0.3, which="both")
    fig.tight_layout()
    return fig


def sso_year(epoch="2015-01-01", altitude_m=500e3, ltan_h=6.0):
    """Seed 000 Fig. 12 analogue: beta and eclipse fraction through a year for a dawn-dusk
    sun-synchronous orbit (Sun from astropy's built-in ephemeris, J2 node drift)."""
    from formulations.core.sun import beta_history, raan_for_ltan, sso_inclination

    a = K.R_EARTH + altitude_m
    i = sso_inclination(a)
    t = np.arange(0, 366) * K.DAY
    beta = beta_history(epoch, t, np.full_like(t, a), i, raan_for_ltan(epoch, ltan_h))
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.8))
    axes[0].plot(t / K.DAY, eclipse_fraction(a, beta) * 100)
    axes[0].set_ylabel("eclipse fraction (%)")
    axes[1].plot(t / K.DAY, np.degrees(np.abs(beta)))
    axes[1].axhline(np.degrees(np.arcsin(K.R_EARTH / a)), color="k", ls=":", lw=0.8, label="eclipses end above")
    axes[1].set_ylabel("|beta| (deg)")
    axes[1].legend(fontsize=8)
    for ax in axes:
        ax.set_xlabel(f"days from {epoch}")
        ax.grid(alpha=0.3)
    fig.suptitle(
        f"Sun-synchronous {altitude_m / 1e3:.0f} km, i {np.degrees(i):.2f} deg, node at {ltan_h:g} h local time"
    )
    fig.tight_layout()
    return fig


def dose_vs_shielding(results):
    """Trapped-particle dose after a year against aluminium thickness (seed 000 Sec III.E)."""
    fig, ax = plt.subplots(figsize=(6.5, 4.2))
    for res in results:
        rad = res.sections["radiation"]
        mils = sorted(rad["trapped_krad_by_mil"], key=float)
        ax.plot([float(m) for m in mils], [rad["trapped_krad_by_mil"][m] for m in mils], "o-", label=res.scenario)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("aluminium shield (mil)")
    ax.set_ylabel("trapped dose after one year (krad, Si)")
    ax.set_title("AE8/AP8 + SHIELDOSE-2, centre of a solid sphere")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7)
    return fig


def storage_fade(cell, ultracap, counts=(4, 28, 52)):
    """Eq. 11 of seed 000 as the suite reads it: the fade shape (A exp(-B c) + C)/(A + C)
    scaled to N cells of 15 W h, against an ultracapacitor bank of the same mass."""
    from formulations.core.energy import storage_capacity

    c = np.arange(0, 3001)
    fig, ax = plt.subplots(figsize=(6.5, 4.2))
    for n in counts:
        e = storage_capacity(c, n, cell.energy_J, cell.deg_A_J, cell.deg_B_per_cycle, cell.deg_C_J)
        ax.plot(c, e / 3600, label=f"{n} x 18650 ({n * cell.mass_kg:.2f} kg)")
        m = n * cell.mass_kg
        ax.axhline(
            m / ultracap.mass_kg * ultracap.energy_J / 3600,
            ls=":",
            lw=0.9,
            color=ax.lines[-1].get_color(),
            label=f"ultracapacitors of {m:.2f} kg (no fade)",
        )
    eq11 = (cell.deg_A_J * np.exp(-cell.deg_B_per_cycle * c) + cell.deg_C_J) / 3600
    ax.plot(c, eq11, "k--", lw=0.8, label="Eq. 11 as printed (kJ -> W h), = 52 cells")
    ax.set_xlabel("cycles (100 % depth of discharge)")
    ax.set_ylabel("usable energy (W h)")
    ax.set_yscale("log")
    ax.set_title("Battery capacity with cycle fade (Eq. 11 shape, scaled to N cells)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=6.5)
    return fig


def lps_coverage(res):
    """Seed 002 Fig. 4 analogues: fewest satellites in view (and usable) over one period
    across the lunar surface, and the count over time at the poles and the worst point."""
    cov, lat, lon = res.artifacts["coverage"], res.artifacts["lat"], res.artifacts["lon"]
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2))
    for ax, key, title in (
        (axes[0], "visible", "fewest in view (>= mask)"),
        (axes[1], "usable", "fewest usable (link closes)"),
    ):
        sc = ax.scatter(lon, lat, c=cov[key].min(axis=0), cmap="viridis", s=9, vmin=0)
        fig.colorbar(sc, ax=ax, label="satellites")
        ax.set_title(f"{cov['walker'].label} at {res.summary['radius_km']:g} km: {title}")
        ax.set_xlabel("longitude (deg)")
        ax.set_ylabel("latitude (deg)")
    t = cov["t"] / 3600
    k_worst = int(np.argmin(cov["visible"].min(axis=0)))
    for idx, label in ((len(lat) - 1, "north pole"), (0, "south pole"), (k_worst, "worst point")):
        axes[2].step(t, cov["visible"][:, idx], where="post", label=f"{label}: in view")
        axes[2].step(t, cov["usable"][:, idx], where="post", ls="--", label=f"{label}: usable")
    axes[2].axhline(4, color="k", lw=0.8, ls=":", label="requirement")
    axes[2].set_xlabel("time (h, one orbital period)")
    axes[2].set_ylabel("satellites")
    axes[2].legend(fontsize=6.5)
    axes[2].grid(alpha=0.3)
    fig.tight_layout()
    return fig


def lps_cost_by_radius(rows, flown_km: float):
    """Constellation cost (hardware and launches) of the fewest-satellite design at each orbit
    radius of the design search, each point labelled with its pattern; the flown one ringed."""
    # one point per radius: the cost does not depend on how the satellites reach their planes
    rows = [r for r in rows if r.get("satellites") and not r.get("arrival", "").startswith("spatial")]
    radius = np.array([r["radius_km"] for r in rows], float)
    fig, ax = plt.subplots(figsize=(7.5, 4.2))
    for key, label, style in (
        ("total_cost_musd", "total", "-o"),
        ("launch_cost_musd", "launches", "--s"),
        ("hardware_cost_musd", "satellite hardware", ":^"),
    ):
        ax.plot(radius, [r[key] for r in rows], style, label=label)
    for r in rows:
        ax.annotate(
            f"{r['walker']}, {r['tx_power_W']:g} W",
            (r["radius_km"], r["total_cost_musd"]),
            textcoords="offset points",
            xytext=(0, 8),
            ha="center",
            fontsize=7,
        )
    here = [r for r in rows if r["radius_km"] == flown_km]
    if here:
        ax.plot([flown_km], [here[0]["total_cost_musd"]], "o", ms=14, mfc="none", mec="k", label="closed design")
    ax.set_xlabel("orbit radius (km)")
    ax.set_ylabel("cost (M$)")
    ax.set_ylim(0, 1.15 * max(r["total_cost_musd"] for r in rows))  # room for the labels
    ax.margins(x=0.08)
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig


def lps_arrival_dv(summary: dict, planes: list[dict]):
    """Delta-V to reach each Walker plane: the planar transfer with Edelbaum's whole plane
    change (Eq. 11) beside the spatial transfer with the RAAN each plane is left to turn."""
    # both transfers' delta-V by the rocket equation on the one exhaust speed (unmargined)
    ratio = np.log(1 / summary["planar_transfer_mf_m0"]) / np.log(1 / summary["transfer_mf_m0"])
    planar_dv = summary["transfer_dv_ms"] * ratio
    labels = ["planar + Eq. 11"] + [f"spatial, plane {p['plane']}\n(month {p['departure_month']})" for p in planes]
    transfer = [planar_dv] + [summary["transfer_dv_ms"]] * len(planes)
    turn = [summary["planar_plane_change_dv_ms"]] + [p["plane_change_left_ms"] for p in planes]
    fig, ax = plt.subplots(figsize=(7.5, 4.2))
    x = np.arange(len(labels))
    ax.bar(x, transfer, label="transfer (GEO to lunar orbit)", color="#4c72b0")
    ax.bar(x, turn, bottom=transfer, label="plane change after arrival (Eq. 11)", color="#dd8452")
    for k in x:
        total = transfer[k] + turn[k]
        ax.annotate(f"{total:.0f} m/s", (k, total), ha="center", va="bottom", fontsize=8)
    ax.set_xticks(x, labels, fontsize=8)
    ax.set_ylabel("delta-V (m/s)")
    ax.set_ylim(0, 1.12 * max(a + b for a, b in zip(transfer, turn)))
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3, axis="y")
    fig.tight_layout()
    return fig


def _plane(ax, title, xlabel, ylabel):
    """Equal-axis trajectory plot with its labels, legend and grid."""
    ax.set_title(title)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.axis("equal")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)


def lunar_trajectory(res):
    """Seed 002 Fig. 2 analogue: the optimized transfer in the Earth-Moon and Sun-Earth synodic frames."""
    from formulations.core import pbrfbp as P

    n = res.sections["nodes"]
    x, y, t = np.asarray(n["x"]), np.asarray(n["y"]), np.asarray(n["t"])
    thr = np.asarray(n["throttle"])
    phi0 = res.summary["sun_phase0_rad"]
    fig, axes = plt.subplots(1, 3, figsize=(18, 5.6))
    ax = axes[0]
    ax.plot(x, y, lw=0.6, color="0.4")
    on = thr > 0.05
    ax.scatter(x[on], y[on], s=2, c=thr[on], cmap="autumn_r", vmin=0, vmax=1, label="thrusting (colour: throttle)")
    ax.plot([-P.MU], [0], "bo", label="Earth")
    ax.plot([1 - P.MU], [0], "o", color="0.5", label="Moon")
    _plane(ax, "Earth-Moon synodic frame", "x (DU)", "y (DU)")
    # Sun-Earth rotating frame centred on the Earth, x away from the Sun, in km
    ang = P.WS * t + phi0  # Sun direction in the Earth-Moon frame
    ex, ey = x + P.MU, y  # Earth-centred
    c, s = np.cos(ang), np.sin(ang)
    xs, ys = -(ex * c + ey * s), -(-ex * s + ey * c)  # rotate so the Sun lies on -x
    mx, my = -c, s  # the Moon, (1, 0) from the Earth, in that frame
    ax = axes[1]
    ax.plot(xs * P.DU / 1e6, ys * P.DU / 1e6, lw=0.8, label="spacecraft")
    ax.plot(mx * P.DU / 1e6, my * P.DU / 1e6, lw=0.4, color="0.6", ls="--", label="Moon")
    ax.plot([0], [0], "bo", label="Earth")
    l2 = 1.5e9 / 1e6
    ax.plot([l2, -l2], [0, 0], "k+", label="Sun-Earth L2 / L1 (~1.5e6 km)")
    _plane(ax, "Sun-Earth synodic frame (Sun towards -x)", "x (1000 km)", "y (1000 km)")
    # the capture spiral, invisible at Earth-Moon scale: Moon-centred, within 40,000 km
    mxk, myk = (x - (1 - P.MU)) * P.DU / 1e3, y * P.DU / 1e3
    near = np.hypot(mxk, myk) < 40e3
    ax = axes[2]
    ax.plot(mxk[near], myk[near], lw=0.3, color="0.4")
    ax.scatter(mxk[near & on], myk[near & on], s=1, c=thr[near & on], cmap="autumn_r", vmin=0, vmax=1)
    ring = np.linspace(0, 2 * np.pi, 200)
    r_t = res.summary["r_final_target_km"]
    ax.plot(r_t * np.cos(ring), r_t * np.sin(ring), "b--", lw=0.8, label=f"target orbit {r_t:g} km")
    ax.plot([0], [0], "o", color="0.5", label="Moon")
    _plane(ax, "capture: Moon-centred synodic frame", "x (1000 km)", "y (1000 km)")
    ax.xaxis.set_major_formatter(lambda v, _: f"{v / 1e3:g}")
    ax.yaxis.set_major_formatter(lambda v, _: f"{v / 1e3:g}")
    fig.suptitle(
        f"{res.scenario}: m0 {res.summary['m0_kg']:g} kg, {res.summary['transfer_days']:.1f} d, "
        f"m_f/m_0 {res.summary['mf_m0']:.4f}"
    )
    fig.tight_layout()
    return fig


def lunar_jumps(res):
    """Per-segment position and velocity jumps of a transfer's DOP853 verification over time (log scale)."""
    seg = res.sections["segments"]
    t = np.asarray(seg["t_days"])
    fig, axes = plt.subplots(1, 2, figsize=(12, 3.8), sharex=True)
    for ax, key, limit, label in (
        (axes[0], "position_jump_km", 0.1, "position jump (km)"),
        (axes[1], "velocity_jump_ms", 0.01, "velocity jump (m/s)"),
    ):
        v = np.maximum(np.asarray(seg[key]), 1e-12)
        for phase in dict.fromkeys(seg["phase"]):
            on = np.asarray(seg["phase"]) == phase
            ax.semilogy(t[on], v[on], ".", ms=2, label=phase)
        ax.axhline(limit, color="r", lw=0.8, ls="--", label="limit per segment")
        ax.set_xlabel("time since GEO departure (days)")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7)
    fig.suptitle(f"{res.scenario}: {len(t)} segments, correction delta-V {res.summary['correction_dv_ms']:.3g} m/s")
    fig.tight_layout()
    return fig


def lunar_controls(results):
    """Seed 002 Fig. 3 analogues: mass, throttle and the thrust-to-velocity angle psi over time."""
    from formulations.core import pbrfbp as P

    fig, axes = plt.subplots(3, 1, figsize=(9, 8.5), sharex=True)
    for res in results:
        n = res.sections["nodes"]
        t = np.asarray(n["t"]) * P.TU / K.DAY
        vx, vy, th = (np.asarray(n[k]) for k in ("vx", "vy", "theta"))
        psi = np.degrees(np.angle(np.exp(1j * (th - np.arctan2(vy, vx)))))
        days = res.summary["transfer_days"]
        lab = f"{res.summary['m0_kg']:g} kg, {days:.1f} d" + (" (time fixed)" if res.summary.get("fixed_time") else "")
        axes[0].plot(t, n["m"], label=lab)
        axes[1].plot(t, n["throttle"], lw=0.7, label=lab)
        axes[2].plot(t, psi, ".", ms=1.5, label=lab)
    axes[0].set_ylabel("mass (kg)")
    axes[1].set_ylabel("throttle pi (-)")
    axes[2].set_ylabel("psi: thrust to synodic velocity (deg)")
    axes[2].set_xlabel("time since GEO departure (days)")
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    return fig


def pareto_fronts(fronts: dict[str, list[dict]]):
    """Epsilon-constraint fronts of the sizing MINLP: escape time against propellant and
    against storage volume; each point labelled with its design."""
    label = {
        "min_propellant": ("propellant_kg", "propellant (kg)"),
        "min_storage_volume": ("storage_volume_U", "storage-unit volume (U)"),
    }
    fig, axes = plt.subplots(1, len(fronts), figsize=(5.2 * len(fronts), 4.2), squeeze=False)
    for ax, (against, rows) in zip(axes[0], fronts.items()):
        key, ylabel = label[against]
        pts = [r for r in rows if r.get("status") == "optimal"]
        ax.plot([r["escape_days"] for r in pts], [r[key] for r in pts], "o-", ms=4)
        for r in pts:
            ax.annotate(
                f"{r['n_storage_units']} {r['storage'].split()[-1]}, {r['propellant']}, {r['form_factor']}",
                (r["escape_days"], r[key]),
                fontsize=6,
                xytext=(3, 3),
                textcoords="offset points",
            )
        ax.set_xlabel("escape time (days)")
        ax.set_ylabel(ylabel)
        ax.set_title(f"Constant thrust: {ylabel.split(' (')[0]} vs escape time")
        ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig


SWEEP_LABELS = {
    "escape_days": "escape time (days)",
    "propellant_kg": "propellant (kg)",
    "orbits": "orbits",
    "dose_krad": "dose (krad)",
    "mf_kg": "final mass (kg)",
}


def sweep(doc: dict):
    """A sweep's metrics against its first axis, one line per value of the other axes that
    vary; hollow markers: the design breaks a constraint (status infeasible), error points
    are left out (they are in the table with their reason)."""
    axes = doc["axes"]
    metrics = [m for m in doc["metrics"] if any(isinstance(r.get(m), (int, float)) for r in doc["rows"])][:3]
    x_key = axes[0]["key"]
    xs = list(axes[0]["values"])
    numeric = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in xs)
    varying = [a["key"] for a in axes[1:] if len(a["values"]) > 1]
    fig, ax_list = plt.subplots(1, max(len(metrics), 1), figsize=(4.6 * max(len(metrics), 1), 3.8), squeeze=False)
    groups: dict = {}
    for r in doc["rows"]:
        groups.setdefault(tuple((k, str(r[k])) for k in varying), []).append(r)
    for ax, m in zip(ax_list[0], metrics):
        for i, (label, rows) in enumerate(groups.items()):
            pts = [r for r in rows if r["status"] != "error" and isinstance(r.get(m), (int, float))]
            if not pts:
                continue
            x = [r[x_key] if numeric else xs.index(r[x_key]) for r in pts]
            color = f"C{i}"
            ax.plot(
                x,
                [r[m] for r in pts],
                "-",
                color=color,
                label=", ".join(f"{k.split('.')[-1]} = {v}" for k, v in label) or None,
            )
            for xi, r in zip(x, pts):
                ax.plot(xi, r[m], "o", ms=5, color=color, mfc=color if r["status"] == "optimal" else "white")
        if not numeric:
            ax.set_xticks(range(len(xs)), [str(v) for v in xs])
        ax.set_xlabel(x_key)
        ax.set_ylabel(SWEEP_LABELS.get(m, m))
        ax.grid(alpha=0.3)
        if len(groups) > 1:
            ax.legend(fontsize=7)
    fig.suptitle(f"Sweep {doc['name']} (hollow: infeasible design)", fontsize=9)
    fig.tight_layout()
    return fig


def uncertainty_cdfs(doc: dict):
    """Empirical CDF of each metric of a Monte Carlo (flown samples; the infeasible ones
    in the curve too), the nominal sample and, on the escape time, the requirement."""
    metrics = [m for m in doc["metrics"] if m in doc["statistics"]["metrics"]][:3]
    fig, axes = plt.subplots(1, max(len(metrics), 1), figsize=(4.4 * max(len(metrics), 1), 3.6), squeeze=False)
    for ax, m in zip(axes[0], metrics):
        v = np.sort([r[m] for r in doc["rows"] if r["status"] != "error" and isinstance(r.get(m), (int, float))])
        ax.step(v, np.arange(1, v.size + 1) / v.size, where="post", color="C0")
        nom = doc["nominal"].get(m)
        if isinstance(nom, (int, float)):
            ax.axvline(nom, color="C2", ls=":", lw=1.2, label=f"nominal {nom:.4g}")
        if m == "escape_days" and doc.get("requirement_days"):
            ax.axvline(
                doc["requirement_days"], color="C3", ls="--", lw=1.2, label=f"requirement {doc['requirement_days']:g} d"
            )
        st = doc["statistics"]["metrics"][m]
        ax.set_title(f"{m}: P10 {st['p10']:.4g}, P50 {st['p50']:.4g}, P90 {st['p90']:.4g}", fontsize=9)
        ax.set_xlabel(m)
        ax.set_ylabel("fraction of samples <= x")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    st = doc["statistics"]
    fig.suptitle(
        f"{doc['name']}: {st['flown']} samples flown, {st['failed']} failed; "
        f"feasible {100 * (st['feasible']['p'] or 0):.0f} %",
        fontsize=10,
    )
    fig.tight_layout()
    return fig


def tornado(doc: dict, metric: str | None = None):
    """Rank correlation (Spearman) of every input with the headline metric, largest first."""
    metric = metric or next(iter(doc["statistics"]["metrics"]), doc["metrics"][0])
    ranks = doc["statistics"]["ranks"]
    items = sorted(
        ((k, v.get(metric)) for k, v in ranks.items()), key=lambda kv: abs(kv[1]) if kv[1] is not None else -1
    )
    fig, ax = plt.subplots(figsize=(7, 0.5 * len(items) + 1.5))
    y = np.arange(len(items))
    vals = [v if v is not None else 0.0 for _, v in items]
    ax.barh(y, vals, color=["C3" if v > 0 else "C0" for v in vals])
    ax.set_yticks(y, [k if v is not None else f"{k} (no spread)" for k, v in items], fontsize=8)
    ax.axvline(0, color="k", lw=0.8)
    ax.set_xlim(-1, 1)
    ax.set_xlabel(f"rank correlation with {metric}")
    ax.set_title(f"{doc['name']}: which inputs move {metric}", fontsize=10)
    ax.grid(alpha=0.3, axis="x")
    fig.tight_layout()
    return fig


def probability_against_load(name: str, robust: dict, nominal_load: float | None = None):
    """The price of robustness: the share of the sized samples that fly feasibly against the
    propellant loaded on the robust design (each sample's least load, from its flight), the
    target, the robust load with its fresh-sample check, and the nominal design's load."""
    c = robust["curve"]
    chosen = robust["rounds"][robust["chosen_round"] - 1]
    fig, ax = plt.subplots(figsize=(7.2, 4.0))
    ax.step(c["load_kg"], c["probability"], where="post", color="C0", label=f"{robust['samples']} sized samples")
    ax.axhline(robust["target"], color="C3", ls="--", lw=1.2, label=f"target P = {robust['target']:g}")
    ax.axhline(
        robust["required_count"] / robust["samples"],
        color="C3",
        ls=":",
        lw=1.0,
        label=f"asked of the samples ({robust['required_count']}/{robust['samples']}, "
        f"confidence {robust['confidence']:g})",
    )
    f = robust["fresh"]
    load = chosen["propellant_loaded_kg"]
    ax.errorbar(
        [load],
        [f["p"]],
        yerr=[[f["se"]], [f["se"]]],
        fmt="o",
        color="C2",
        capsize=4,
        label=f"robust load {load:.3f} kg: fresh P = {f['p']:.3f} ± {f['se']:.3f}",
    )
    if nominal_load is not None:
        ax.axvline(nominal_load, color="0.4", ls="-.", lw=1.0, label=f"nominal design's load {nominal_load:.3f} kg")
    lo = min([x for x in c["load_kg"] if x > 0] + [load]) * 0.95
    ax.set_xlim(lo, max(c["load_kg"][-1], load) * 1.03)
    ax.set_ylim(0, 1.02)
    ax.set_xlabel("propellant loaded on the robust design, kg")
    ax.set_ylabel("share of samples flying feasibly")
    ax.set_title(f"{name}: probability of a feasible flight against the propellant load", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    return fig
