"""Mission and vehicle sizing for small spacecraft with electric propulsion.

The orchestration layer: catalogs and scenarios in, validated dataclasses, blocks from
:mod:`formulations`, solvers, result documents and reports out.
"""

__version__ = "0.1.0"
