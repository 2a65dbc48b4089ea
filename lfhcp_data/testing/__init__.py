"""Test and benchmark support, never imported by the pipeline and left out of the wheel.

``peers``: the public code's approaches (cvxpylayers decoder, per-beam renderer, per-window loop),
kept as oracles for tests and as peers for benchmarks. ``synthetic_dataset``: a format-v1 dataset
made without a pipeline run. ``decoder_problems``: random decoder inputs shaped like training
batches. The import layers (pyproject ``[tool.importlinter]``) put this package above the CLI,
so no shipped module can import it.
"""
