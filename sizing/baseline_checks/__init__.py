"""Baseline checks, one module per paper area, each with its :class:`~sizing.baseline_checks.framework.CheckSet`."""

from sizing.baseline_checks import escape, lunar, vehicle

CHECK_SETS = (escape.check, lunar.check, vehicle.check)
"""Every module's checks; :func:`sizing.baselines.registry` reads them from here."""
