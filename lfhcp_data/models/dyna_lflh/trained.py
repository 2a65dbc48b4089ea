"""The trained Dyna-LfLH model file: LfH-CP's format (``models.checkpoint``) holding a ``MotionHallucinator``.

The file is written by ``models.checkpoint.save_model`` (its configuration carries
``method = "dyna-lflh"``); this reads it back into the two networks.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from lfhcp_data.config.dyna_lflh import DynaLfLHConfig
from lfhcp_data.errors import InputError
from lfhcp_data.models.checkpoint import MODEL_FORMAT, load_tensors
from lfhcp_data.models.dyna_lflh.network import MotionHallucinator
from lfhcp_data.store.location import StorePath


@dataclass(frozen=True)
class TrainedMotionModel:
    """A trained Dyna-LfLH h_psi: its configuration, the final network and the network at the end of phase 1."""

    config: DynaLfLHConfig
    final: MotionHallucinator
    phase1: MotionHallucinator


def load_motion_model(path: StorePath, device: torch.device | str = "cpu") -> TrainedMotionModel:
    """Read a Dyna-LfLH model file onto ``device``, both networks in eval mode."""
    fix = "re-run the hallucinate stage with hallucinate.method = dyna-lflh"
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise InputError(str(path), "model", f"unreadable ({exc.strerror or exc})", fix) from None
    payload = load_tensors(data, str(path), "model", fix)
    config = payload.get("config") if isinstance(payload, dict) else None
    if payload.get("format") != MODEL_FORMAT or not isinstance(config, dict):
        raise InputError(str(path), "format", f"not a {MODEL_FORMAT} file", fix)
    if config.get("method") != "dyna-lflh":
        raise InputError(
            str(path), "config.method", f"is {config.get('method', 'lfh-cp')!r}, not dyna-lflh", fix
        )
    parsed = DynaLfLHConfig.model_validate(config)
    networks = []
    for key in ("state_dict", "phase1_state_dict"):
        network = MotionHallucinator.from_config(parsed)
        network.load_state_dict(payload[key])
        networks.append(network.to(device).eval())
    return TrainedMotionModel(parsed, networks[0], networks[1])
