"""The report's figures and page, free of file I/O: arrays in, PNG bytes or HTML text out.

One module per figure family: ``coverage`` (DCS curve and subsets), ``critical_points`` (the
critical-point map and one window's generated trajectories), ``reconstructions`` (phase 1 vs
phase 2), ``training`` (loss curves), ``outcomes`` (what each stage kept and dropped), ``scans``
(example LiDAR scans); ``png`` renders a figure with matplotlib's Agg canvas, ``html`` builds the
self-contained page. The ``report`` stage (``lfhcp_data.stages.report``) reads the run and calls them.
"""

from __future__ import annotations
