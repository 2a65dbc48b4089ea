"""``worlds import-dynabarn``: DynaBARN's ``.world`` files and obstacle keyframes as one worlds file."""

from __future__ import annotations


def import_dynabarn() -> None:
    """Write a worlds file from DynaBARN's .world files and their obstacles' keyframes."""
    raise NotImplementedError("being written (issue 24 part 2)")
