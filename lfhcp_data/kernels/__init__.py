"""Numerical kernels: pure numpy / torch functions with documented array shapes and no I/O."""
