"""The one exception family users see: every bad input names the file, the field and the fix."""

from __future__ import annotations


class LfhcpError(Exception):
    """Base class for every error lfhcp-data reports to a user (exit code non-zero, no traceback)."""


class InputError(LfhcpError):
    """Bad user data or configuration.

    The message always reads ``<file>: <field>[ row <row>]: <problem>. Fix: <fix>`` so that a user
    can find the offending value without reading our code.
    """

    def __init__(self, file: str, field: str, problem: str, fix: str, row: int | None = None):
        self.file, self.field, self.problem, self.fix, self.row = str(file), field, problem, fix, row
        where = f"{self.field} row {row}" if row is not None else self.field
        super().__init__(f"{self.file}: {where}: {problem}. Fix: {fix}")

    def __reduce__(self) -> tuple[type[InputError], tuple[str, str, str, str, int | None]]:
        """Rebuild from the constructor's arguments, so the error survives a worker process boundary."""
        return (type(self), (self.file, self.field, self.problem, self.fix, self.row))


class DiskError(InputError):
    """The file system refused a read or write: full, read-only, no permission, moved away."""


class StageError(LfhcpError):
    """A stage could not run (missing upstream output, lock held, ...)."""


class RenamedKeyWarning(FutureWarning):
    """A configuration key was given by the name it had before a rename: it still works, for now."""


class InputWarning(UserWarning):
    """Input taken, but maybe not as its writer meant: a default stands in for a missing value, or a
    part was skipped. One line naming the file and the part, shown as such by the CLI."""
