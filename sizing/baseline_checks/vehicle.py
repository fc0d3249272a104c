"""Checks of the vehicle tables: seed 000 Table 1 and seed 002 Table 4 (mass, cost)."""

from __future__ import annotations

from sizing.baseline_checks.framework import CheckSet, Context, Outcome

check = CheckSet()


def _rows(ctx: Context, vehicle: str):
    return ctx.catalog.vehicle(vehicle)


def _t1(ctx):
    rows = _rows(ctx, "cat-3u")
    mass = sum(c.mass_kg for c in rows)
    vol = sum(c.volume_U or 0.0 for c in rows)
    iris = next(c for c in rows if c.name.startswith("Iris"))
    return rows, mass, vol, iris


@check("veh.t1_total_mass", "closed")
def _t1_mass(ctx):
    rows, mass, _, iris = _t1(ctx)
    return Outcome(
        mass,
        (
            f"the {len(rows)} rows of Table 1 sum to {mass:.2f} kg; the printed 3.03 kg "
            f"matches the sum without the Iris transponder ({mass - iris.mass_kg:.2f} kg). "
            "The paper's Sec V.B totals (5.78 kg) build on the printed 3.03 kg"
        ),
        explained=abs(mass - iris.mass_kg - 3.03) < 0.015,
    )


@check("veh.t1_total_volume", "closed")
def _t1_volume(ctx):
    rows, _, vol, iris = _t1(ctx)
    tenth = [c.name for c in rows if c.volume_U == 0.10]
    return Outcome(
        vol,
        (
            f"the rows sum to {vol:.2f} U; the printed 1.49 U equals the sum without "
            f"the Iris transponder ({iris.volume_U} U) and one of the 0.10 U rows "
            f"({', '.join(tenth)}): {vol - iris.volume_U - 0.10:.2f} U. Sec V.B's 2.88 U "
            "builds on the printed 1.49 U"
        ),
        explained=abs(vol - iris.volume_U - 0.10 - 1.49) < 0.005,
    )


@check("veh.t1_max_mass", "input")
def _max_mass(ctx):
    return Outcome(ctx.catalog.form_factors["3U"].mass_max_waiver_kg, "form_factors.csv 3U waiver limit")


@check("veh.t1_max_volume", "input")
def _max_vol(ctx):
    return Outcome(ctx.catalog.form_factors["3U"].volume_usable_U, "form_factors.csv 3U usable volume")


def _allowance(quantity: str, unit: str, printed_total: float, printed_allowance: float):
    """Table 1's allowance row: the limit minus the total, by the rows and by the printed total."""

    def fn(ctx):
        _, mass, vol, _ = _t1(ctx)
        ff = ctx.catalog.form_factors["3U"]
        limit, total = (ff.mass_max_waiver_kg, mass) if quantity == "mass" else (ff.volume_usable_U, vol)
        return Outcome(
            limit - total,
            (
                f"{limit:g} {unit} - {total:.2f} {unit} (rows) = {limit - total:.2f} {unit}; with the printed total, "
                f"{limit:g} - {printed_total:g} = {limit - printed_total:.2f} {unit}. The printed "
                f"{printed_allowance:g} {unit} follows from neither (it would need a "
                f"{limit - printed_allowance:.2f} {unit} total)"
            ),
            explained=True,
        )

    return fn


check("veh.t1_allow_mass", "closed")(_allowance("mass", "kg", 3.03, 3.68))
check("veh.t1_allow_volume", "closed")(_allowance("volume", "U", 1.49, 1.48))


@check("con.t4_dry_mass", "closed")
def _t4_mass(ctx):
    rows = _rows(ctx, "lps-3u")
    return Outcome(sum(c.mass_kg for c in rows) * 1e3, f"sum of the {len(rows)} rows of Table 4")


@check("con.t4_known_cost", "closed")
def _t4_cost(ctx):
    rows = _rows(ctx, "lps-3u")
    known = [c.cost_kusd for c in rows if c.cost_kusd is not None]
    return Outcome(
        sum(known), f"sum of the {len(known)} priced rows of Table 4 ({len(rows) - len(known)} rows have no price)"
    )
