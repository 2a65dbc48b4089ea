"""Experiments: which dataset variant trains planners that succeed in closed loop.

A spec (:mod:`.spec`) names a base pipeline, its variants as ``--set`` overrides, a planner schedule
with its training seeds and the worlds. :func:`.run.run_experiment` builds each variant's dataset
(sharing every stage a variant does not change, by fingerprint: :mod:`.reuse`), trains a planner per
(variant, seed), evaluates each variant's planners and the baselines on the same worlds, and writes
one table and one figure (:mod:`.table`, :mod:`.figure`) as a versioned artefact.
"""
