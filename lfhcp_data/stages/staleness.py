"""Why a stage is stale: what differs between the manifest it was built with and what the run expects now.

Three kinds of cause, each named precisely so a user can tell a harmless rebuild from a surprise:
the code (which modules' sources changed, were added or dropped, which package versions moved), the
configuration (which keys, old -> new), and the inputs (which upstream stages or source files now
have another fingerprint).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from lfhcp_data.store.code_identity import CodeIdentity
from lfhcp_data.store.manifest import StageManifest


@dataclass(frozen=True)
class ConfigChange:
    """One configuration key (dotted path into the stage's table) whose value differs."""

    key: str
    old: Any
    new: Any


@dataclass(frozen=True)
class StaleReasons:
    """Every difference between a stage's built manifest and the current expectation."""

    code: list[str] = field(default_factory=list)
    config: list[ConfigChange] = field(default_factory=list)
    inputs: list[str] = field(default_factory=list)
    other: list[str] = field(default_factory=list)

    def lines(self) -> list[str]:
        """One short human line per cause."""
        out = [f"code: {c}" for c in self.code]
        out += [f"config: {c.key} {c.old!r} -> {c.new!r}" for c in self.config]
        out += [f"inputs: {name} changed" for name in self.inputs]
        return out + self.other

    def as_json(self) -> dict[str, Any]:
        """The same causes for ``status --json``."""
        return {
            "code": self.code,
            "config": [{"key": c.key, "old": c.old, "new": c.new} for c in self.config],
            "inputs": self.inputs,
            "other": self.other,
        }


def stale_reasons(
    built: StageManifest | None,
    code: CodeIdentity,
    config: Mapping[str, Any],
    inputs: Mapping[str, str] | None,
) -> StaleReasons:
    """Why ``built`` (None: a manifest this version cannot read) is not what ``code``, ``config`` and ``inputs`` ask for."""
    if built is None:
        return StaleReasons(
            other=["built by an older lfhcp-data whose manifest format this version does not read"]
        )
    return StaleReasons(
        code=_code_changes(built.code.modules, built.code.packages, built.code.salt, code),
        config=config_changes(built.config, config),
        inputs=sorted(
            k
            for k in set(built.inputs) | set(inputs or {})
            if inputs is not None and built.inputs.get(k) != inputs.get(k)
        ),
    )


def _code_changes(
    modules: Mapping[str, str], packages: Mapping[str, str], salt: str, code: CodeIdentity
) -> list[str]:
    changes = []
    for name in sorted(set(modules) | set(code.modules)):
        if name not in code.modules:
            changes.append(f"{name} no longer imported")
        elif name not in modules:
            changes.append(f"{name} newly imported")
        elif modules[name] != code.modules[name]:
            changes.append(f"{name} changed")
    for dist in sorted(set(packages) | set(code.packages)):
        if packages.get(dist) != code.packages.get(dist):
            changes.append(
                f"package {dist} {packages.get(dist, 'absent')} -> {code.packages.get(dist, 'absent')}"
            )
    if salt != code.salt:
        changes.append(f"salt {salt!r} -> {code.salt!r}")
    return changes


def config_changes(old: Mapping[str, Any], new: Mapping[str, Any], prefix: str = "") -> list[ConfigChange]:
    """Every dotted key whose value differs between two nested configuration dicts, sorted."""
    changes = []
    for key in sorted(set(old) | set(new)):
        a, b = old.get(key), new.get(key)
        if isinstance(a, Mapping) and isinstance(b, Mapping):
            changes += config_changes(a, b, f"{prefix}{key}.")
        elif a != b:
            changes.append(ConfigChange(f"{prefix}{key}", a, b))
    return changes
