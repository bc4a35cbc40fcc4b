"""Scenarios: demos, benchmarks and the command line."""
