"""Baseline checks, one module per paper area; importing this package registers them."""

from sizing.baseline_checks import escape, lunar, vehicle  # noqa: F401
