"""Named plugins of one kind (planners, exporters, odometry sources), found by name or import path.

A :class:`Registry` maps names to *import paths* (``package.module:attribute``), so registering
costs nothing and a worker process finds the same object by importing the same path. The package
registers its built-ins the same way a third party does, and a distribution adds its own through
an entry-point group, read on first use::

    # in the third party's pyproject.toml
    [project.entry-points."lfhcp_data.planners"]
    mine = "my_package.planner:make_planner"

Wherever a name is accepted, so is an import path itself (``my_package.planner:make_planner``),
for code that is not installed as a distribution.
"""

from __future__ import annotations

import importlib
import importlib.metadata
import re
from typing import Any, Generic, TypeVar

from lfhcp_data.errors import InputError

T = TypeVar("T")

#: ``package.module:attribute`` (the attribute may be dotted: ``module:Class.factory``).
IMPORT_PATH = re.compile(r"^[A-Za-z_][\w.]*:[A-Za-z_][\w.]*$")


def load_object(path: str, what: str = "object") -> Any:
    """The object at ``package.module:attribute``; an InputError naming the path when it is not there."""
    if not IMPORT_PATH.match(path):
        raise InputError(path, what, "not an import path", "write package.module:attribute")
    module_name, _, attribute = path.partition(":")
    try:
        found: Any = importlib.import_module(module_name)
    except ImportError as exc:
        raise InputError(
            path,
            what,
            f"module {module_name} cannot be imported ({exc})",
            "install the package that provides it, or fix the path",
        ) from None
    for part in attribute.split("."):
        if not hasattr(found, part):
            raise InputError(
                path, what, f"{module_name} has no attribute {attribute}", "check the attribute's name"
            )
        found = getattr(found, part)
    return found


class Registry(Generic[T]):
    """The plugins of one ``kind`` (a word for messages): built-ins registered by the package, and
    every entry point of ``group`` (loaded on first use). A later registration of a name wins."""

    def __init__(self, kind: str, group: str):
        self.kind, self.group = kind, group
        self._paths: dict[str, str] = {}
        self._entry_points_read = False

    def register(self, name: str, path: str) -> None:
        """Make ``name`` stand for the object at the import path ``path`` (imported only when used)."""
        if not IMPORT_PATH.match(path):
            raise ValueError(
                f"{self.kind} {name!r}: {path!r} is not an import path (package.module:attribute)"
            )
        self._paths[name] = path

    def _read_entry_points(self) -> None:
        if self._entry_points_read:
            return
        self._entry_points_read = True
        for entry in importlib.metadata.entry_points(group=self.group):
            self._paths.setdefault(entry.name, entry.value)  # a built-in's name stays the built-in

    def names(self) -> list[str]:
        """Every registered name, built-ins first (nothing is imported)."""
        self._read_entry_points()
        return list(self._paths)

    def path(self, name_or_path: str) -> str:
        """The import path of a registered name, or ``name_or_path`` itself when it is an import path."""
        self._read_entry_points()
        if name_or_path in self._paths:
            return self._paths[name_or_path]
        if IMPORT_PATH.match(name_or_path):
            return name_or_path
        raise InputError(
            name_or_path,
            self.kind,
            f"no {self.kind} of that name",
            f"use one of {', '.join(self.names())}, an import path package.module:attribute, "
            f"or install a distribution that registers one in the entry-point group {self.group}",
        )

    def load(self, name_or_path: str) -> T:
        """The object a registered name or an import path stands for."""
        loaded: T = load_object(self.path(name_or_path), self.kind)
        return loaded
