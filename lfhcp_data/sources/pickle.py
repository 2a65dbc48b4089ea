"""The LfH pickle format (docs/method.md section 1), read without running anything in the file.

A pickle is a program: loading one with :func:`pickle.load` can call any importable function.
:class:`NumpyOnlyUnpickler` resolves only the globals numpy itself uses to rebuild arrays and
scalars, so a pickle naming anything else (``os.system``, ``builtins.eval``, ...) is refused
with an InputError before any of it runs; dicts, lists, strings and numbers need no globals.

The format: a dict of arrays ``pos`` (T, 3), ``ori`` (T, 4) x y z w, ``vel`` (T, 3) world
frame, ``ang_vel`` (T, 3), ``cmd_vel`` (T,), ``cmd_ang_vel`` (T,), float32, 50 Hz, no stamps
(``t = arange(T) / 50``). Other keys are ignored.
"""

from __future__ import annotations

import pickle
from collections.abc import Callable
from pathlib import Path
from typing import BinaryIO

import numpy as np

from lfhcp_data.config.ingest import IngestConfig
from lfhcp_data.errors import InputError
from lfhcp_data.sources.formats import SourceFormat, has_suffix
from lfhcp_data.sources.odometry import Odometry
from lfhcp_data.sources.validate import Label, RawOdometry, check_file, check_present, validate

PICKLE_RATE_HZ = 50.0
PICKLE_KEYS: tuple[str, ...] = ("pos", "ori", "vel", "ang_vel", "cmd_vel", "cmd_ang_vel")


def _latin1_bytes(text: object, encoding: object) -> bytes:
    """The one use of ``_codecs.encode`` numpy pickles make (protocols 0-2 store bytes as latin-1 text)."""
    if not isinstance(text, str) or encoding not in ("latin1", "latin-1"):
        raise pickle.UnpicklingError("_codecs.encode is admitted only to turn latin-1 text into bytes")
    return text.encode("latin-1")


def _numpy_globals() -> dict[tuple[str, str], Callable[..., object]]:
    """(module, name) -> object for every global numpy writes when pickling arrays and scalars.

    The objects are taken from numpy's own reductions, so they are right for the installed numpy;
    both the numpy 1 (``numpy.core``) and numpy 2 (``numpy._core``) module names map to them.
    """
    reconstruct = _reducer(np.zeros(1), 2)  # multiarray._reconstruct: empty array of a given dtype
    scalar = _reducer(np.float32(0), 2)  # multiarray.scalar: a numpy scalar from dtype and bytes
    frombuffer = _reducer(np.zeros(1), 5)  # numeric._frombuffer: protocol 5 arrays
    admitted: dict[tuple[str, str], Callable[..., object]] = {
        ("numpy", "ndarray"): np.ndarray,
        ("numpy", "dtype"): np.dtype,
        ("_codecs", "encode"): _latin1_bytes,
    }
    for core in ("numpy.core", "numpy._core"):
        admitted[(f"{core}.multiarray", "_reconstruct")] = reconstruct
        admitted[(f"{core}.multiarray", "scalar")] = scalar
        admitted[(f"{core}.numeric", "_frombuffer")] = frombuffer
    return admitted


def _reducer(obj: object, protocol: int) -> Callable[..., object]:
    """The callable that pickles ``obj`` at ``protocol`` name to rebuild it."""
    rebuild = obj.__reduce_ex__(protocol)[0]
    if not callable(rebuild):
        raise TypeError(f"numpy's reduction of {type(obj).__name__} is not a callable: {rebuild!r}")
    return rebuild


ADMITTED_GLOBALS = _numpy_globals()


class NumpyOnlyUnpickler(pickle.Unpickler):
    """An unpickler that resolves only :data:`ADMITTED_GLOBALS` and refuses every other global.

    Python 2 pickles load too (their byte strings are decoded as latin-1, as numpy expects).
    """

    def __init__(self, stream: BinaryIO, file: str):
        super().__init__(stream, encoding="latin1")
        self._file = file

    def find_class(self, module: str, name: str) -> Callable[..., object]:
        """The admitted object for ``module.name``, or an InputError before anything is called."""
        try:
            return ADMITTED_GLOBALS[(module, name)]
        except KeyError:
            raise InputError(
                self._file,
                "pickle",
                f"refused global {module}.{name}: only numpy arrays, dicts, lists and numbers are "
                "read, and nothing in the file was run",
                "re-save the data as a dict of numpy arrays, or convert it to Parquet",
            ) from None


def load_restricted(path: Path) -> object:
    """Unpickle ``path`` with :class:`NumpyOnlyUnpickler`; a truncated or corrupt file is an InputError."""
    check_file(path)
    with path.open("rb") as stream:
        try:
            return NumpyOnlyUnpickler(stream, str(path)).load()
        except InputError:
            raise
        except Exception as exc:  # any failure to decode untrusted bytes means a bad file (many types)
            raise InputError(
                str(path),
                "pickle",
                f"cannot be read as a pickle of numpy arrays ({type(exc).__name__}: {exc})",
                "the file is truncated, corrupt or not a pickle; copy or export it again",
            ) from None


def read_pickle(path: Path, config: IngestConfig) -> Odometry:
    """Read a recording in the LfH pickle format: an Odometry on the ``config.rate_hz`` clock."""
    data = load_restricted(path)
    file = str(path)
    if not isinstance(data, dict):
        raise InputError(
            file, "pickle", f"holds a {type(data).__name__}, not a dict", "store a dict of arrays"
        )
    check_present(data, PICKLE_KEYS, file, "key", f"store a dict with keys {', '.join(PICKLE_KEYS)}")
    pos = data["pos"]
    steps = pos.shape[0] if isinstance(pos, np.ndarray) and pos.ndim else 0  # validate checks the shape
    t = np.arange(steps, dtype=np.float64) / PICKLE_RATE_HZ
    raw = RawOdometry(
        t=t,
        pos=pos,
        ori=data["ori"],
        vel=data["vel"],
        ang_vel=data["ang_vel"],
        cmd_t=t,
        cmd_v=data["cmd_vel"],
        cmd_w=data["cmd_ang_vel"],
        labels={
            "t": Label.single("pos"),  # the stamps are pos row numbers
            "pos": _columns("pos", 3),
            "ori": _columns("ori", 4),
            "vel": _columns("vel", 3),
            "ang_vel": _columns("ang_vel", 3),
            "cmd_t": Label.single("pos"),
            "cmd_v": Label.single("cmd_vel"),
            "cmd_w": Label.single("cmd_ang_vel"),
        },
    )
    return validate(raw, file, config)


def _columns(key: str, width: int) -> Label:
    """The label of a (T, width) pickle array: ``key`` and ``key[:, i]``."""
    return Label(key, tuple(f"{key}[:, {i}]" for i in range(width)))


PICKLE = SourceFormat(
    read_pickle,
    has_suffix(".p", ".pkl", ".pickle"),
    "the LfH pickle: float32 arrays pos, ori, vel, ang_vel, cmd_vel, cmd_ang_vel at 50 Hz",
)
