"""Algebraic models: plain numeric physics in :mod:`formulations.core` and one Pyomo
block builder per physical concern. Nothing here reads files or imports :mod:`sizing`."""
