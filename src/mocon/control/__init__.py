"""Sampling-based motion control: losses, samplers (uniform, Gaussian, CMA-ES, the prior), tracker."""
