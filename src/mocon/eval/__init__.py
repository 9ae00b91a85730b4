"""Metrics, dataset loaders and the benchmark tables."""
