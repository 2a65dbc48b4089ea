"""The identity of the code a stage runs, derived from the source itself: nobody bumps a number.

A stage's code is its module plus every ``lfhcp_data`` module it can reach through imports, found
by reading the sources (``ast``), not by importing them: ``import a.b`` and ``from a.b import c``
reach ``a.b``, its parent packages (importing a module runs their ``__init__``) and ``a.b.c`` when
that is a module; relative imports are resolved against the importing module; imports inside
functions count (that code may run); imports under ``if TYPE_CHECKING:`` and inside a module-level
``__getattr__`` (PEP 562 lazy attributes, reached only by naming the attribute) do not. The identity
is the sha256 of every reached module's normalised syntax tree, by name, plus the versions of the
third-party distributions those modules import whose output reaches the bytes
(:data:`BYTES_PACKAGES`), plus an optional hand salt. The tree is the module's ``ast`` without its
docstrings (module, class, function and attribute ones), so comments, docstrings and formatting never make a stage
stale, while any change to what the code does (a constant, a name, an expression) does; an edit to a
module no stage imports changes nothing. A stage defined outside the package (a plugin, a test) is
identified by its own module's source and the ``lfhcp_data`` modules it reaches; anything else it
depends on needs its ``code_salt``.
"""

from __future__ import annotations

import ast
import hashlib
import importlib.metadata
import sys
from collections.abc import Iterator
from dataclasses import dataclass
from functools import cache
from pathlib import Path

from lfhcp_data.store.hashing import canonical_json

PACKAGE = "lfhcp_data"
#: The folder of the package whose sources are read (the installed copy that is running).
PACKAGE_DIR = Path(__file__).resolve().parents[1]
#: Third-party distributions whose behaviour reaches a stage's output bytes: their version is part of
#: the code identity of a stage that imports them. Others (typer, rich, pydantic, fsspec) only move
#: or describe bytes. Zarr's codecs live in numcodecs, so a stage importing zarr also records it.
BYTES_PACKAGES = frozenset(
    {"numpy", "scipy", "torch", "zarr", "numcodecs", "pyarrow", "polars", "rosbags", "matplotlib"}
)
IMPLIED_PACKAGES = {"zarr": ("numcodecs",)}


@dataclass(frozen=True)
class CodeIdentity:
    """What a stage's output was computed by: ``sha256`` over ``modules`` (module name -> sha256 of its
    normalised syntax tree), ``packages`` (distribution -> version) and ``salt``."""

    sha256: str
    modules: dict[str, str]
    packages: dict[str, str]
    salt: str = ""


def code_identity(module: str, salt: str = "") -> CodeIdentity:
    """The identity of ``module`` (an ``lfhcp_data`` module name) and everything it reaches."""
    modules, imported = reachable(module)
    digests = {name: _source_digest(name) for name in modules}
    packages = {
        dist: version for dist in sorted(_distributions(imported)) if (version := _version(dist)) is not None
    }
    payload = {"modules": digests, "packages": packages, "salt": salt}
    return CodeIdentity(hashlib.sha256(canonical_json(payload).encode()).hexdigest(), digests, packages, salt)


@cache
def reachable(module: str) -> tuple[tuple[str, ...], frozenset[str]]:
    """Every ``lfhcp_data`` module ``module`` reaches (sorted, itself included) and the top-level
    names of the third-party modules they import."""
    if _source_file(module) is None:
        raise ValueError(
            f"{module} is neither a module of {PACKAGE} at {PACKAGE_DIR} nor an imported module with a source file"
        )
    seen: set[str] = set()
    external: set[str] = set()
    todo = [module]
    while todo:
        name = todo.pop()
        if name in seen:
            continue
        seen.add(name)
        if _is_ours(name):
            todo.extend(_parents(name))
        for target in _imports(name):
            if _is_ours(target):
                todo.extend(_modules_named(target))
            elif target.split(".")[0] not in sys.stdlib_module_names:
                external.add(target.split(".")[0])
    return tuple(sorted(seen)), frozenset(external)


def _source_file(module: str) -> Path | None:
    """The source of an ``lfhcp_data`` module (``a/b.py`` or ``a/b/__init__.py``), or of an imported module
    outside the package (a stage defined elsewhere, by a plugin or a test), None if there is none."""
    if module != PACKAGE and not module.startswith(PACKAGE + "."):
        loaded = getattr(sys.modules.get(module), "__file__", None)
        return Path(loaded) if loaded and loaded.endswith(".py") else None
    parts = module.split(".")[1:]
    base = PACKAGE_DIR.joinpath(*parts)
    for candidate in (base.with_suffix(".py") if parts else None, base / "__init__.py"):
        if candidate is not None and candidate.is_file():
            return candidate
    return None


def _is_ours(module: str) -> bool:
    return module == PACKAGE or module.startswith(PACKAGE + ".")


def _is_package(module: str) -> bool:
    source = _source_file(module)
    return source is not None and source.name == "__init__.py"


def _parents(module: str) -> Iterator[str]:
    """The packages whose ``__init__`` runs before ``module``: lfhcp_data, lfhcp_data.a, ..."""
    parts = module.split(".")
    for i in range(1, len(parts)):
        yield ".".join(parts[:i])


def _modules_named(target: str) -> list[str]:
    """``target`` if it is a module, else the module it names an attribute of (``a.b.C`` -> ``a.b``)."""
    while target and _source_file(target) is None:
        target = target.rpartition(".")[0]
    return [target] if target else []


@cache
def _source_digest(module: str) -> str:
    """The sha256 of ``module``'s syntax tree without docstrings (:func:`normalised_tree`)."""
    source = _source_file(module)
    if source is None:
        raise ValueError(f"{module} has no source file under {PACKAGE_DIR}")
    return hashlib.sha256(normalised_tree(source.read_bytes(), str(source)).encode()).hexdigest()


def normalised_tree(source: bytes | str, filename: str = "<source>") -> str:
    """What a module's code does, as text: its ``ast.dump`` without positions and without string
    statements (the docstrings of the module, its classes and functions, and attribute docstrings:
    expressions that do nothing). Comments and layout are not in the tree; two sources with the same
    result run the same code."""
    tree = ast.parse(source, filename=filename)
    for node in ast.walk(tree):
        for name in ("body", "orelse", "finalbody"):
            statements = getattr(node, name, None)
            if isinstance(statements, list):
                setattr(node, name, [s for s in statements if not _is_string_statement(s)])
    return ast.dump(tree, annotate_fields=False, include_attributes=False)


def _is_string_statement(statement: ast.AST) -> bool:
    return (
        isinstance(statement, ast.Expr)
        and isinstance(statement.value, ast.Constant)
        and isinstance(statement.value.value, str)
    )


@cache
def _imports(module: str) -> tuple[str, ...]:
    """Absolute names of what ``module`` imports (``from a import b`` gives ``a`` and ``a.b``)."""
    source = _source_file(module)
    if source is None:
        return ()
    tree = ast.parse(source.read_bytes(), filename=str(source))
    package = module if _is_package(module) else module.rpartition(".")[0]
    found: list[str] = []
    for node in _import_nodes(tree):
        if isinstance(node, ast.Import):
            found.extend(alias.name for alias in node.names)
            continue
        base = _absolute(node.module, node.level, package)
        found.append(base)
        found.extend(f"{base}.{alias.name}" for alias in node.names if alias.name != "*")
    return tuple(found)


def _absolute(module: str | None, level: int, package: str) -> str:
    """The absolute name of ``from <level dots><module> import ...`` written in ``package``."""
    if level == 0:
        return module or ""
    parts = package.split(".")
    base = parts[: len(parts) - (level - 1)]
    return ".".join([*base, module] if module else base)


def _import_nodes(tree: ast.Module) -> Iterator[ast.Import | ast.ImportFrom]:
    """Every import statement of a module except those under ``if TYPE_CHECKING:`` and inside a
    module-level ``__getattr__``."""
    todo: list[ast.AST] = []
    for statement in tree.body:
        if isinstance(statement, ast.FunctionDef) and statement.name == "__getattr__":
            continue
        todo.append(statement)
    while todo:
        node = todo.pop()
        if isinstance(node, ast.If) and _is_type_checking(node.test):
            todo.extend(node.orelse)
            continue
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            yield node
            continue
        todo.extend(ast.iter_child_nodes(node))


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def _distributions(imported: frozenset[str]) -> set[str]:
    """The :data:`BYTES_PACKAGES` distributions that provide the imported top-level names."""
    providers = importlib.metadata.packages_distributions()
    found: set[str] = set()
    for name in imported:
        for provider in providers.get(name, [name]):
            dist = provider.lower()
            if dist in BYTES_PACKAGES:
                found.add(dist)
                found.update(IMPLIED_PACKAGES.get(dist, ()))
    return found


def _version(distribution: str) -> str | None:
    try:
        return importlib.metadata.version(distribution)
    except importlib.metadata.PackageNotFoundError:
        return None
