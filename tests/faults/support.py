"""Helpers of the fault-injection suite (issue 13): running the CLI, judging a refusal, damaging
datasets and run stores, probing a reader in a bounded child process, and worker tasks that pause.

Everything here works through the package's public surface (the CLI, ``LfHCPDataset``,
``verify_dataset``, ``dataset_coverage``, ``publish_run``) and through the files on disk, so the
tests demand behaviour, not an implementation.
"""

from __future__ import annotations

import contextlib
import ctypes
import hashlib
import json
import os
import re
import resource
import signal
import struct
import subprocess
import sys
import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from tests.runs import TINY as TINY_RUN

REPO = Path(__file__).resolve().parents[2]
CLI = [sys.executable, "-m", "lfhcp_data.cli"]
#: One torch thread, passive OpenMP waits, the repository importable (workers import this module).
CHILD_ENV = {**os.environ, "OMP_NUM_THREADS": "1", "OMP_WAIT_POLICY": "PASSIVE", "PYTHONPATH": str(REPO)}

#: The suite's TINY run (tests/runs.py) with some windows accepted by the filter and small shards,
#: so that sample and render have critical sequences and several shards to work on (a later --set wins).
TINY = TINY_RUN + [
    f"--set={key}"
    for key in (
        "filter.max_loss_ratio=10",
        "sample.samples_per_window=4",
        "sample.windows_per_task=8",
        "render.rows_per_chunk=8",
        "render.rows_per_shard=16",
    )
]
#: Stages in pipeline order.
STAGES = ("ingest", "window", "hallucinate", "filter", "sample", "render", "coverage", "report")
TMP_PREFIX = (
    ".tmp-"  # what a writer's temporaries start with (README: "Files are written to a temporary name")
)
COMPLETE = "_COMPLETE"  # a stage folder's completion marker, written last


# --- running the CLI and judging what it printed -------------------------------------------------


@dataclass(frozen=True)
class Outcome:
    """What a command did: exit code, everything it printed, and the exception that escaped (in-process only)."""

    code: int
    output: str
    exception: BaseException | None = None


def run_cli(*args: str, timeout: float = 300, preexec_fn: Any = None) -> Outcome:
    """``python -m lfhcp_data.cli ARGS`` in a child process, run from the repository root."""
    proc = subprocess.run(
        [*CLI, *args],
        cwd=REPO,
        env=CHILD_ENV,
        capture_output=True,
        text=True,
        timeout=timeout,
        preexec_fn=preexec_fn,
    )
    return Outcome(proc.returncode, proc.stdout + proc.stderr)


def invoke(*args: str) -> Outcome:
    """The CLI in this process (Typer's CliRunner); an exception the CLI let escape is kept, not raised."""
    from typer.testing import CliRunner

    from lfhcp_data.cli import app

    result = CliRunner().invoke(app, list(args), catch_exceptions=True)
    escaped = (
        result.exception
        if result.exception is not None and not isinstance(result.exception, SystemExit)
        else None
    )
    return Outcome(result.exit_code, result.output, escaped)


def error_line(outcome: Outcome) -> str:
    """The one ``error:`` line of a refused command (fails the test when there is none, or several)."""
    assert outcome.exception is None, (
        f"the command raised {type(outcome.exception).__name__}: {outcome.exception} (a traceback, not an error line)"
    )
    assert "Traceback" not in outcome.output, f"a traceback was printed:\n{outcome.output[-3000:]}"
    assert outcome.code != 0, (
        f"the command succeeded (exit 0) where it must refuse:\n{outcome.output[-2000:]}"
    )
    lines = [line for line in outcome.output.splitlines() if line.startswith("error:")]
    assert len(lines) == 1, (
        f"expected exactly one line starting 'error:', got {len(lines)}:\n{outcome.output[-3000:]}"
    )
    return lines[0]


HOUSE = re.compile(r"^error: (?P<file>.+?): (?P<where>.+?): (?P<problem>.+)\. Fix: (?P<fix>.+)$")


def assert_refused(
    outcome: Outcome, file: str, field: str | None = None, row: int | None = None
) -> re.Match[str]:
    """A refusal in the house format ``error: <file>: <field>[ row R]: <problem>. Fix: <fix>``.

    ``file`` must be part of the file segment, ``field`` part of the field segment, and ``row``
    (when given) the row the field segment names. Returns the match (groups file, where, problem, fix).
    """
    line = error_line(outcome)
    match = HOUSE.match(line)
    assert match, f"not in the house format '<file>: <field>[ row R]: <problem>. Fix: <fix>': {line}"
    assert file in match["file"], (
        f"the error names file {match['file']!r}, expected one containing {file!r}: {line}"
    )
    if field is not None:
        assert field in match["where"], (
            f"the error names field {match['where']!r}, expected {field!r}: {line}"
        )
    if row is not None:
        assert re.search(rf"\brow {row}$", match["where"]), f"the error does not name row {row}: {line}"
    return match


def assert_error_names(
    exc: BaseException, file: str, field: str | None = None, row: int | None = None
) -> None:
    """A library refusal: an InputError whose ``file`` contains ``file``, ``field`` contains ``field``, at ``row``."""
    from lfhcp_data.errors import InputError

    assert isinstance(exc, InputError), f"{type(exc).__name__}: {exc} is not an InputError"
    assert file in exc.file, f"the error names file {exc.file!r}, expected one containing {file!r}: {exc}"
    if field is not None:
        assert field in exc.field, f"the error names field {exc.field!r}, expected {field!r}: {exc}"
    if row is not None:
        assert exc.row == row, f"the error names row {exc.row}, expected {row}: {exc}"


def temporaries(root: Path) -> list[Path]:
    """Every ``.tmp-*`` file or folder under ``root`` (what a writer killed or failed mid-write left)."""
    return sorted(p for p in root.rglob(f"{TMP_PREFIX}*")) if root.exists() else []


def assert_nothing_half_written(run: Path, never_started: Iterable[str] = STAGES) -> None:
    """No temporaries, no folder of a stage that never started writing, and no run folder holding only ``.lock``."""
    assert not temporaries(run), f"temporaries left behind: {temporaries(run)}"
    if not run.exists():
        return
    names = {p.name for p in run.iterdir()}
    assert names - {".lock"}, f"{run} was left holding only {sorted(names)} (a lock-only run folder)"
    started = sorted(n for n in never_started if (run / n).exists())
    assert not started, (
        f"stage folders {started} were left by a refused command (status shows them as partial)"
    )


# --- recordings, and damaging datasets and run stores --------------------------------------------


def write_csv(path: Path, data: dict[str, np.ndarray]) -> Path:
    """A recording in the pickle's keys (T rows at 50 Hz) as the tabular reader's CSV: columns
    t, x .. wz, cmd_v, cmd_w in SI units, world frame."""
    t = np.arange(len(data["pos"])) / 50.0
    columns = np.column_stack(
        [t, data["pos"], data["ori"], data["vel"], data["ang_vel"], data["cmd_vel"], data["cmd_ang_vel"]]
    )
    header = "t,x,y,z,qx,qy,qz,qw,vx,vy,vz,wx,wy,wz,cmd_v,cmd_w"
    np.savetxt(path, columns, delimiter=",", header=header, comments="", fmt="%.9g")
    return path


def sha256(path: Path) -> str:
    """Hex sha256 of a file's bytes."""
    return hashlib.sha256(path.read_bytes()).hexdigest()


EMPTY_SHA256 = hashlib.sha256(b"").hexdigest()


def reseal(folder: Path, empty: Sequence[str] = ()) -> None:
    """Make a damaged dataset folder self-consistent again, as an attacker or a careless tool would.

    Rewrites ``manifest.parquet`` from the files now there (following links, as a naive tool
    does; the paths in ``empty``, e.g. links to ``/dev/zero``, are listed as 0 bytes with the
    sha256 of nothing, which is what their size says), then ``dataset.json``'s ``fingerprint``,
    ``manifest_sha256``, ``counts`` (from ``samples.parquet``) and ``checksum``, so that only the
    damage itself is left to find.
    """
    from lfhcp_data.dataset.files import FileRow, data_rows, listed, manifest_bytes
    from lfhcp_data.dataset.info import counts_of, json_checksum
    from lfhcp_data.store.hashing import files_digest

    followed = [
        p for p in sorted(folder.rglob("*")) if p.is_file()
    ]  # rglob and is_file follow links, as a naive tool does
    rows = [
        FileRow(rel, 0, EMPTY_SHA256)
        if rel in empty
        else FileRow(rel, p.stat().st_size, hashlib.sha256(p.read_bytes()).hexdigest())
        for p in followed
        if listed(rel := p.relative_to(folder).as_posix())
    ]
    rows += [FileRow(rel, 0, EMPTY_SHA256) for rel in empty if rel not in {r.path for r in rows}]
    manifest = manifest_bytes(rows)
    (folder / "manifest.parquet").write_bytes(manifest)
    info = folder / "dataset.json"
    if not info.exists():
        return
    document = json.loads(info.read_text())
    document["fingerprint"] = files_digest((r.path, r.bytes, r.sha256) for r in data_rows(rows))
    document["manifest_sha256"] = hashlib.sha256(manifest).hexdigest()
    document["counts"] = counts_of(pq.read_table(folder / "samples.parquet")).model_dump()
    document["checksum"] = json_checksum(document)
    info.write_text(json.dumps(document, indent=2) + "\n")


def edit_dataset_json(folder: Path, **changes: Any) -> None:
    """Change top-level keys of ``dataset.json`` (a dict value is merged one level deep), keeping its checksum valid."""
    from lfhcp_data.dataset.info import json_checksum

    path = folder / "dataset.json"
    document = json.loads(path.read_text())
    for key, value in changes.items():
        document[key] = (
            {**document[key], **value}
            if isinstance(value, dict) and isinstance(document.get(key), dict)
            else value
        )
    document["checksum"] = json_checksum(document)
    path.write_text(json.dumps(document, indent=2) + "\n")


def array_meta(folder: Path, array: str) -> dict[str, Any]:
    """The parsed ``zarr.json`` of one array of a dataset folder's ``dataset.zarr``."""
    return json.loads((folder / "dataset.zarr" / array / "zarr.json").read_text())


def write_array_meta(folder: Path, array: str, meta: dict[str, Any]) -> None:
    """Replace one array's ``zarr.json``."""
    (folder / "dataset.zarr" / array / "zarr.json").write_text(json.dumps(meta, indent=2))


def shard_file(folder: Path, array: str, shard: int) -> Path:
    """The file of shard ``shard`` of ``array`` (axis 0 only is split, so every other index is 0)."""
    ndim = len(array_meta(folder, array)["shape"])
    return folder / "dataset.zarr" / array / "c" / str(shard) / Path(*["0"] * (ndim - 1))


def shard_index(blob: bytes, chunks_per_shard: int) -> list[tuple[int, int]]:
    """(offset, nbytes) of every chunk of a shard file (zarr's sharding codec, index at the end + crc32c)."""
    index = blob[-(16 * chunks_per_shard + 4) : -4]
    return [struct.unpack_from("<QQ", index, 16 * i) for i in range(chunks_per_shard)]


def replace_samples(folder: Path, table: pa.Table) -> None:
    """Write ``samples.parquet`` as given (the schema of the table is kept)."""
    pq.write_table(table, folder / "samples.parquet", compression="zstd", store_schema=True)


def rehash_stage_manifest(stage_dir: Path) -> None:
    """Recompute the sizes and sha256 of every output a stage's ``manifest.json`` lists (after an edit)."""
    path = stage_dir / "manifest.json"
    manifest = json.loads(path.read_text())
    for output in manifest["outputs"]:
        file = stage_dir / output["path"]
        output["bytes"], output["sha256"] = file.stat().st_size, sha256(file)
    path.write_text(json.dumps(manifest, indent=2) + "\n")


def zstd_bomb(decoded_bytes: int) -> bytes:
    """A valid zstd frame of ``decoded_bytes`` zero bytes made of RLE blocks: about 4 bytes per 128 KiB.

    Frame header: magic, descriptor 0xE0 (8-byte content size, single segment, no checksum),
    content size; then blocks whose 3-byte header is ``last | type << 1 | size << 3`` with type 1
    (RLE: one byte repeated ``size`` times, size <= 128 KiB).
    """
    block = 1 << 17
    full, rest = divmod(decoded_bytes, block)
    sizes = [block] * full + ([rest] if rest else [])
    out = bytearray(struct.pack("<IBQ", 0xFD2FB528, 0xE0, decoded_bytes))
    for i, size in enumerate(sizes):
        header = (1 if i == len(sizes) - 1 else 0) | (1 << 1) | (size << 3)
        out += header.to_bytes(3, "little") + b"\x00"
    return bytes(out)


# --- probing a reader in a bounded child process --------------------------------------------------

PROBE = r"""
import json, resource, sys, threading
from lfhcp_data.errors import LfhcpError
names = {name: getattr(__import__(module, fromlist=[name]), name) for name, module in json.loads(sys.argv[2]).items()}
result = {"memory_errors": []}


def local(frame, event, arg):
    if event == "exception" and issubclass(arg[0], MemoryError):
        result["memory_errors"].append(f"{frame.f_code.co_filename}:{frame.f_lineno} {frame.f_code.co_name}")
    return local


def tracer(frame, event, arg):
    frame.f_trace_lines = False
    return local


if sys.argv[3] == "trace":  # every MemoryError passing through Python code, even one a reader catches and reports
    sys.settrace(tracer)
    threading.settrace(tracer)
try:
    value = eval(compile(sys.argv[1], "<probe>", "eval"), {"__builtins__": __builtins__, **names})
    result["returned"] = repr(value)[:500]
    result["ok"] = getattr(value, "ok", None)
    result["problems"] = [[p.file, p.problem] for p in getattr(value, "problems", [])]
except BaseException as exc:
    result.update(error=type(exc).__name__, lfhcp=isinstance(exc, LfhcpError), message=str(exc)[:2000],
                  file=getattr(exc, "file", None), field=getattr(exc, "field", None), row=getattr(exc, "row", None))
sys.settrace(None)
threading.settrace(None)
def peak_rss():
    # VmHWM: this process's own peak. ru_maxrss would also count the parent's resident set at the fork
    # that started us (Linux carries it across exec), so the probe of a large pytest would look large.
    try:
        with open("/proc/self/status") as status:
            return next(int(line.split()[1]) * 1024 for line in status if line.startswith("VmHWM:"))
    except (OSError, StopIteration):
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
result["maxrss_bytes"] = peak_rss()
print("PROBE " + json.dumps(result))
"""

MEMORY_CAP = 1_500_000_000  # bytes of heap a probe may take (RLIMIT_DATA): far below every bomb here


def probe(
    expression: str,
    names: dict[str, str],
    *,
    timeout: float = 90,
    memory_cap: int = MEMORY_CAP,
    trace_memory_errors: bool = False,
) -> dict[str, Any]:
    """Evaluate ``expression`` in a child process limited to ``memory_cap`` bytes of heap and ``timeout`` s.

    ``names``: name -> module to import it from. Returns what happened: ``returned`` (and ``ok``,
    ``problems`` for a VerifyReport) or ``error``, ``lfhcp``, ``message``, ``file``, ``field``,
    ``row``; always ``maxrss_bytes`` (peak resident memory) and ``memory_errors`` (where a
    MemoryError passed through Python code, with ``trace_memory_errors``); ``timed_out`` when it
    was killed. A reader that would read forever or decode a bomb hits the limits instead of the machine.
    """

    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_DATA, (memory_cap, memory_cap))

    try:
        argv = [
            sys.executable,
            "-c",
            PROBE,
            expression,
            json.dumps(names),
            "trace" if trace_memory_errors else "plain",
        ]
        proc = subprocess.run(
            argv, cwd=REPO, env=CHILD_ENV, capture_output=True, text=True, timeout=timeout, preexec_fn=limit
        )
    except subprocess.TimeoutExpired:
        return {"timed_out": True}
    lines = [line for line in proc.stdout.splitlines() if line.startswith("PROBE ")]
    assert lines, f"the probe died (exit {proc.returncode}):\n{proc.stderr[-3000:]}"
    return {"timed_out": False, **json.loads(lines[-1][len("PROBE ") :])}


def assert_probe_refused(result: dict[str, Any], file: str, field: str | None = None) -> None:
    """The probed call ended, within its limits, with an LfhcpError naming ``file`` (and ``field``)."""
    assert not result["timed_out"], "the reader did not finish (it read forever or blocked on a special file)"
    assert "error" in result, f"the reader returned {result.get('returned')} instead of refusing"
    assert result["error"] != "MemoryError" and "MemoryError" not in result["message"], (
        f"the reader ran out of memory ({result['error']}: {result['message']})"
    )
    assert result["lfhcp"], f"{result['error']}: {result['message']} is not an LfhcpError"
    assert not result["memory_errors"], (
        f"the reader ran out of memory on the way (at {result['memory_errors'][:3]}) before refusing"
    )
    text = f"{result.get('file')} {result.get('field')} {result['message']}"
    assert file in text, f"the error does not name {file!r}: {result['message']}"
    if field is not None:
        assert field in text, f"the error does not name {field!r}: {result['message']}"


def drop_write_override() -> None:
    """In a child before exec: lose CAP_DAC_OVERRIDE, so that even root obeys a folder's write bits."""
    if os.geteuid() == 0:
        libc = ctypes.CDLL(None, use_errno=True)
        if libc.prctl(24, 1, 0, 0, 0) != 0:  # PR_CAPBSET_DROP, CAP_DAC_OVERRIDE
            raise OSError(ctypes.get_errno(), "prctl(PR_CAPBSET_DROP)")


# --- processes --------------------------------------------------------------------------------------


def descendants_of(pid: int) -> dict[int, str]:
    """Live descendants of process ``pid`` (children, their children, ...) -> their start time
    (field 22 of /proc/PID/stat), read from /proc."""
    parents: dict[int, list[int]] = {}
    started: dict[int, str] = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit() and (fields := _stat(int(entry.name))) is not None and fields[0] != "Z":
            parents.setdefault(int(fields[1]), []).append(int(entry.name))
            started[int(entry.name)] = fields[19]
    found, todo = {}, list(parents.get(pid, []))
    while todo:
        child = todo.pop()
        found[child] = started[child]
        todo += parents.get(child, [])
    return found


def alive(processes: dict[int, str]) -> list[int]:
    """The processes (pid -> start time) still running: not gone, not a zombie, not a reused pid."""
    live = []
    for pid, started in processes.items():
        fields = _stat(pid)
        if fields is not None and fields[0] != "Z" and fields[19] == started:
            live.append(pid)
    return live


def _stat(pid: int) -> list[str] | None:
    """Fields 3.. of /proc/PID/stat (state, ppid, ...), or None when the process is gone."""
    try:
        text = Path(f"/proc/{pid}/stat").read_text()
    except (FileNotFoundError, ProcessLookupError, PermissionError):
        return None
    return text[text.rindex(")") + 2 :].split()


def wait_until(condition: Any, timeout: float, poll: float = 0.05) -> bool:
    """Poll ``condition()`` until it is true or ``timeout`` s have passed; returns its last value."""
    deadline = time.monotonic() + timeout
    while True:
        value = condition()
        if value or time.monotonic() >= deadline:
            return bool(value)
        time.sleep(poll)


def kill_all(pids: Sequence[int]) -> None:
    """SIGKILL processes this test started (orphans a failing test would otherwise leave running)."""
    for pid in pids:
        with contextlib.suppress(ProcessLookupError):
            os.kill(pid, signal.SIGKILL)


def files_under(root: Path) -> dict[str, int]:
    """Every file under ``root`` -> its size (a snapshot to compare with later; a file renamed
    away while it is taken is left out)."""
    found = {}
    for path in root.rglob("*"):
        try:
            if path.is_file():
                found[path.relative_to(root).as_posix()] = path.stat().st_size
        except FileNotFoundError:
            continue
    return found


# --- tasks that pause inside a worker (imported by spawned workers by module name) -----------------


def pause_in_worker(paused_dir: str, go_file: str) -> None:
    """Record this worker's pid in ``paused_dir``, then poll until ``go_file`` exists (a worker mid-task)."""
    Path(paused_dir, str(os.getpid())).write_text("paused\n")
    while not os.path.exists(go_file):
        time.sleep(0.05)


def paused_write(task: tuple[str, str, str, int]) -> int:
    """A LocalExecutor task: pause (see :func:`pause_in_worker`), then write ``out_dir/part-<i>``."""
    paused_dir, go_file, out_dir, i = task
    pause_in_worker(paused_dir, go_file)
    Path(out_dir, f"part-{i}").write_text(f"written by {os.getpid()}\n")
    return i


#: The real ``sample_task`` where a driver replaced the module's with :func:`paused_sample_task`.
REAL_SAMPLE_TASK: Any = None


def paused_sample_task(task: Any) -> int:
    """``sample_task`` that first pauses in its worker (paths from $LFHCP_FAULTS_PAUSED, $LFHCP_FAULTS_GO)."""
    from lfhcp_data.stages import sample

    pause_in_worker(os.environ["LFHCP_FAULTS_PAUSED"], os.environ["LFHCP_FAULTS_GO"])
    return (REAL_SAMPLE_TASK or sample.sample_task)(task)


#: A driver: ``python -c PAUSED_CLI ARGS...`` runs the CLI with every sample task paused in its worker.
PAUSED_CLI = (
    "import sys; import lfhcp_data.stages.sample as sample; from tests.faults import support; "
    "support.REAL_SAMPLE_TASK = sample.sample_task; sample.sample_task = support.paused_sample_task; sys.argv = ['lfhcp-data', *sys.argv[1:]]; "
    "from lfhcp_data.cli import main; main()"
)
#: A parent: ``python -c PAUSED_POOL PAUSED GO OUT`` runs four paused_write tasks on LocalExecutor(2).
PAUSED_POOL = (
    "import sys; from lfhcp_data.executors import LocalExecutor; from tests.faults import support; "
    "paused, go, out = sys.argv[1:4]; "
    "pool = LocalExecutor(2); pool.run(support.paused_write, [(paused, go, out, i) for i in range(4)], lambda task, result: None); pool.close()"
)
