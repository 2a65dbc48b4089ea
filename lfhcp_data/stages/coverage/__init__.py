"""Stage ``coverage``: the Dataset Coverage Score (docs/method.md section 8) of a rendered dataset.

One pass over the dataset, one task per shard (or per ``sequences_per_task`` sequences): a task
reads only the obstacle arrays of its sequences (``pose``, ``obstacles``, ``obstacle_velocity``,
``obstacle_kind``, ``obstacle_radius``; never the scans), turns every critical obstacle at every one
of the 47 rendered steps into (r, theta, s, psi) and folds them, with the sequence's sample id, into
the kernel's min-sample-id grids (:mod:`lfhcp_data.kernels.coverage`). The parent merges the
grids by elementwise minimum, which depends neither on the split nor on the order, so the result is
exact, the same for any number of workers, and memory stays at one task's worth of arrays whatever
the dataset's size. Random (augmentation) obstacles go to a grid of their own and never touch the
headline; the samples-vs-coverage curve, the two-obstacle score and the authors'-frame diagnostic
(``authors``: theta and psi turned by each window's world base yaw, on every 4th accepted window,
the likeliest recipe of the paper's 62.21 %; it needs the run's window and filter stages) come
from the same pass. Only that diagnostic is shown beside the paper's numbers, and only when it is
computed the paper's way (Table I's bounds on the authors' grid, S2 >= 50).

Outputs in ``<run>/coverage/``: ``coverage.json`` (:class:`Coverage`) and ``coverage.parquet``
(one row per component subset, :data:`COVERAGE_SCHEMA`). :func:`dataset_coverage` does the same
for any dataset folder or fsspec URL (a published version or a run's render folder): the CLI's
``lfhcp-data coverage DATASET``.

Modules: ``stage`` (the stage), ``document`` (the two output documents, the paper's numbers and the
console headline), ``grids`` (the grids of a pass and one task's work, run in workers), ``stream``
(opening a dataset, the parallel pass, the summary), ``authors`` (the diagnostic's recipe). This
package module imports none of them, so a module that reads only the document (the report) does
not depend on the stage's code.
"""
