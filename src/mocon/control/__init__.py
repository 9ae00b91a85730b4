"""Sampling-based motion control: losses, samplers (uniform, Gaussian, CMA-ES; the prior plugs in), beam tracker."""
