"""Benchmarks and model checks (python -m runners.checks.<name>)."""
