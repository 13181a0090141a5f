"""Slow, obvious plain-Python/NumPy references for every fast JAX path. Tests compare them exactly."""
