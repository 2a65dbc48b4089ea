"""One device policy for every command that trains or decodes: the device asked for, or an error."""

from __future__ import annotations

import pytest
import torch

from lfhcp_data.errors import InputError
from lfhcp_data.models.device import check_device_name, resolve_device


def test_the_cpu_is_always_there_and_names_are_checked_without_torch():
    assert resolve_device("cpu") == torch.device("cpu")
    for name in ("cpu", "cuda", "cuda:1"):
        assert check_device_name(name) == name
    for bad in ("mps", "gpu", "cuda:x", ""):
        with pytest.raises(InputError, match="--device"):
            check_device_name(bad)


@pytest.mark.skipif(torch.cuda.is_available(), reason="this machine has CUDA")
def test_cuda_without_a_gpu_is_refused_not_run_on_the_cpu():
    with pytest.raises(InputError, match="CUDA is not available on this machine. Fix: use --device cpu"):
        resolve_device("cuda")


@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA device")
def test_a_cuda_index_beyond_the_machines_devices_is_refused():
    with pytest.raises(InputError, match="CUDA device"):
        resolve_device(f"cuda:{torch.cuda.device_count()}")
