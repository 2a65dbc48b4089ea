"""The one device policy of every training and decoding command: the device asked for, or an error.

``--device cuda`` on a machine without CUDA is refused before any work starts, rather than quietly
run on the CPU at a fraction of the speed: a run that a user expects to take minutes on a GPU must
not take a day without a word.
"""

from __future__ import annotations

import re
from typing import TYPE_CHECKING

from lfhcp_data.errors import InputError

if TYPE_CHECKING:
    import torch

#: What ``--device`` accepts: the CPU, or a CUDA device (``cuda``, ``cuda:N``).
DEVICE_PATTERN = re.compile(r"^(cpu|cuda(:\d+)?)$")


def check_device_name(device: str) -> str:
    """``device`` if it names the CPU or a CUDA device (checked without importing torch), else an InputError."""
    if not DEVICE_PATTERN.match(device):
        raise InputError("--device", device, "not a device this package trains on", "use cpu, cuda or cuda:N")
    return device


def resolve_device(device: str | torch.device) -> torch.device:
    """The torch device for ``device`` (``cpu``, ``cuda`` or ``cuda:N``), refusing a CUDA device this
    machine does not have, by name and index."""
    import torch

    name = check_device_name(str(device))
    resolved = torch.device(name)
    if resolved.type == "cuda":
        if not torch.cuda.is_available():
            raise InputError("--device", name, "CUDA is not available on this machine", "use --device cpu")
        if resolved.index is not None and resolved.index >= torch.cuda.device_count():
            raise InputError(
                "--device",
                name,
                f"this machine has {torch.cuda.device_count()} CUDA device(s)",
                "use --device cuda or cuda:0",
            )
    return resolved
