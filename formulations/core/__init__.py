"""Unit-free numeric physics in SI (numpy-friendly), shared by the Pyomo blocks, their
forward-simulation initializers and the validating propagators."""
