"""Sim-to-real gap diagnosis: measurement records, twin probes, effect library, blind selftest."""
