"""Independent re-propagation of solved escape trajectories (two-body Cartesian
dynamics, finite burns, DOP853; :mod:`formulations.core.propagate`), compared with the
orbit-averaged models the studies optimize."""

from __future__ import annotations

import time

from formulations.core.constants import DAY
from formulations.core.perigee import PerigeeProblem
from formulations.core.propagate import perigee_cartesian, spiral_cartesian


def _compare(model_t, model_prop, prop, wall, **extra) -> dict:
    return {
        "escape_days": prop.t_f / DAY,
        "propellant_kg": prop.propellant,
        "model_escape_days": model_t / DAY,
        "model_propellant_kg": model_prop,
        "time_rel_diff": prop.t_f / model_t - 1,
        "propellant_rel_diff": prop.propellant / model_prop - 1,
        "wall_s": wall,
        **extra,
    }


def validate_spiral(r0, r_target, m0, delta, p, isp_s, cos_loss, model_t, model_prop) -> dict:
    """Constant-power tangential thrust, integrated to the target radius."""
    t0 = time.perf_counter()
    prop = spiral_cartesian(r0, r_target, m0, delta, p, isp_s, cos_loss)
    return _compare(
        model_t, model_prop, prop, time.perf_counter() - t0, method="Cartesian DOP853, thrust along velocity"
    )


def validate_perigee(prob: PerigeeProblem, sol: dict) -> dict:
    """The optimized burn sequence flown with finite burns centred on perigee."""
    t0 = time.perf_counter()
    p_last = float(sol["p"][-1])

    def extra_tau(k):
        return min(float(prob.storage.capacity(k)) / (p_last + prob.p_bus), prob.tau_max)

    prop = perigee_cartesian(
        prob.r_p,
        prob.r_target,
        prob.m0,
        prob.delta,
        prob.isp_s,
        sol["p"],
        sol["tau"],
        extra_tau=extra_tau,
        cos_loss=prob.cos_loss,
    )
    return _compare(
        sol["T"],
        float(prob.m0 - sol["m"][-1]),
        prop,
        time.perf_counter() - t0,
        burns=prop.burns,
        extra_burns=prop.extra_burns,
        apogee_after_schedule_km=prop.r_a_scheduled / 1e3,
        method="Cartesian DOP853 finite burns centred on perigee, Kepler coasts",
    )
