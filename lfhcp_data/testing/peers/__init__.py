"""Reference implementations of the public code's approaches, kept as oracles for tests and peers for benchmarks.

They are deliberately plain (one item at a time, Python loops) and never used by the pipeline.
"""
