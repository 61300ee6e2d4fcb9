"""Benchmark suites (``zoo_configs/``): running them as RL Zoo training runs and aggregating the results."""
