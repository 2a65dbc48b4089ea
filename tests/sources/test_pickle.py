"""The restricted unpickler: numpy arrays load from every protocol, anything else is refused unrun."""

from __future__ import annotations

import builtins
import os
import pickle
import subprocess
from pathlib import Path

import numpy as np
import pytest

from lfhcp_data.errors import InputError
from lfhcp_data.kernels.frames import world_to_body
from lfhcp_data.sources import read_source
from lfhcp_data.sources.pickle import load_restricted
from tests.factories import recording, write_pickle

SHARED_RECORDING = Path(__file__).resolve().parents[2].parent / "shared" / "data" / "jackal-odometry-1ms.p"


class _Reduces:
    """An object that pickles as a call of ``func(*args)``: how a pickle smuggles in a program."""

    def __init__(self, func, *args):
        self.func, self.args = func, args

    def __reduce__(self):
        return self.func, self.args


def test_a_pickle_that_runs_a_command_is_refused_and_the_command_never_runs(tmp_path, config):
    marker = tmp_path / "pwned"
    payload = {**recording(300), "note": _Reduces(os.system, f"touch {marker}")}
    path = write_pickle(tmp_path / "evil.p", payload)

    with pytest.raises(InputError) as caught:
        read_source(path, config)

    assert not marker.exists(), "the restricted unpickler ran the command"
    assert caught.value.file == str(path)
    assert "refused global" in caught.value.problem
    assert f"{os.system.__module__}.system" in caught.value.problem  # posix.system on Linux
    # The payload is live: an ordinary unpickler does run it, so the check above means something.
    pickle.loads(path.read_bytes())
    assert marker.exists()


@pytest.mark.parametrize(
    ("func", "args", "name"),
    [
        (builtins.eval, ("1 + 1",), "eval"),
        (subprocess.call, (["true"],), ".call"),  # protocols 0-2 name it commands.call
        (np.load, ("anything.npy",), "numpy.load"),
        (getattr, ("text", "upper"), "getattr"),
    ],
)
@pytest.mark.parametrize("protocol", [0, 2, 5])
def test_every_global_but_numpy_array_rebuilding_is_refused(tmp_path, func, args, name, protocol):
    path = write_pickle(tmp_path / "bad.p", {"pos": _Reduces(func, *args)}, protocol=protocol)
    with pytest.raises(InputError, match="refused global") as caught:
        load_restricted(path)
    assert name in caught.value.problem  # builtins appear as __builtin__ in protocols 0-2


@pytest.mark.parametrize("protocol", range(pickle.HIGHEST_PROTOCOL + 1))
def test_numpy_arrays_and_scalars_load_from_every_protocol(tmp_path, protocol, config):
    data = {**recording(300), "rate": np.float32(50.0), "names": ["a", "b"]}
    loaded = load_restricted(write_pickle(tmp_path / "ok.p", data, protocol=protocol))
    for key, value in data.items():
        if isinstance(value, np.ndarray):
            assert loaded[key].dtype == value.dtype and np.array_equal(loaded[key], value), key
    assert loaded["rate"] == np.float32(50.0) and loaded["names"] == ["a", "b"]
    odom = read_source(write_pickle(tmp_path / "ok.pkl", data, protocol=protocol), config)
    assert len(odom.t) == 300


def test_codecs_encode_is_admitted_only_for_latin1_bytes(tmp_path):
    # PROTO 2; GLOBAL _codecs.encode; ('abc', 'rot13'); REDUCE; STOP: a call numpy never makes.
    path = tmp_path / "codec.p"
    path.write_bytes(b"\x80\x02c_codecs\nencode\nX\x03\x00\x00\x00abcX\x05\x00\x00\x00rot13\x86R.")
    assert pickle.loads(path.read_bytes()) == "nop"
    with pytest.raises(InputError, match="latin-1"):
        load_restricted(path)


def test_the_pickle_reader_keeps_values_and_makes_a_50hz_clock(tmp_path, rec, config):
    odom = read_source(write_pickle(tmp_path / "rec.pickle", rec), config)
    np.testing.assert_array_equal(odom.t, np.arange(len(rec["pos"])) / 50.0)
    np.testing.assert_array_equal(odom.pos, rec["pos"].astype(np.float64))
    np.testing.assert_array_equal(odom.vel, rec["vel"].astype(np.float64))
    np.testing.assert_array_equal(odom.cmd_v, rec["cmd_vel"].astype(np.float64))
    np.testing.assert_array_equal(odom.cmd_w, rec["cmd_ang_vel"].astype(np.float64))
    np.testing.assert_allclose(np.linalg.norm(odom.ori, axis=1), 1.0, atol=1e-15)
    np.testing.assert_allclose(odom.ori, rec["ori"], atol=1e-6)


@pytest.fixture(scope="module")
def real_recording() -> Path:
    """The real Jackal recording beside the project, or a skip saying where it was looked for."""
    if not SHARED_RECORDING.is_file():
        pytest.skip(f"real recording not found at {SHARED_RECORDING} (a fresh clone has no ../shared)")
    return SHARED_RECORDING


def test_the_real_recording_loads_with_world_frame_velocity(real_recording, config):
    odom = read_source(real_recording, config)

    assert len(odom.t) == 25249
    np.testing.assert_allclose(np.diff(odom.t), 0.02, atol=1e-12)
    for name in ("t", "pos", "ori", "vel", "ang_vel", "cmd_v", "cmd_w"):
        assert getattr(odom, name).dtype == np.float64 and np.isfinite(getattr(odom, name)).all(), name
    np.testing.assert_allclose(np.linalg.norm(odom.ori, axis=1), 1.0, atol=1e-12)
    # vel is the world-frame velocity: it matches central differences of the position.
    error = np.abs(np.gradient(odom.pos, 0.02, axis=0) - odom.vel)[:, :2]
    assert np.median(error) < 1e-3 and error.max() < 0.1
    # ...and not the body-frame one, which differs wherever the robot does not face +x.
    body_error = np.abs(np.gradient(odom.pos, 0.02, axis=0) - world_to_body(odom.vel, odom.ori))[:, :2]
    assert np.median(body_error) > 0.1
    speed = np.linalg.norm(odom.vel[:, :2], axis=1)
    path_length = np.linalg.norm(np.diff(odom.pos[:, :2], axis=0), axis=1).sum()
    assert 0.7 < speed.mean() < 0.9 and 400 < path_length < 420  # docs/method.md: about 0.8 m/s, 411 m
