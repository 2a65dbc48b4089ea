"""Names of the files every stage folder holds, as constants so no module spells them twice."""

from __future__ import annotations

MANIFEST = "manifest.json"  # the stage's StageManifest, written just before the marker
COMPLETE = "_COMPLETE"  # completion marker, holding the fingerprint; written last
BUILDING = "_BUILDING"  # the fingerprint this folder is being built for (partial work may be resumed)
LOCK = ".lock"  # run-wide lock file, holds the PID of the process that owns the run
SCRATCH = "_scratch"  # a stage's resumable work in progress: kept for its fingerprint, never an output, dropped at commit
TMP_PREFIX = ".tmp-"  # prefix of files and folders not yet renamed into place
