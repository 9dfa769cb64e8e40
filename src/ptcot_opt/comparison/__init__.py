"""Comparing planners: metrics, the scenario × method harness, campaigns."""
