"""The trained-model file and the resumable training checkpoint, both plain tensors and numbers.

Both are ``torch.save`` dictionaries of tensors, numbers, strings, lists and dicts only, read back
with ``torch.load(..., weights_only=True)`` (never a full pickle, :func:`load_tensors`), and written
atomically, so a kill leaves the previous file or the new one.
"""

from __future__ import annotations

import io
import pickle
import warnings
from dataclasses import dataclass
from typing import Any

import torch

from lfhcp_data.config.hallucinate import HallucinateConfig
from lfhcp_data.errors import InputError
from lfhcp_data.models.hallucinator import Hallucinator
from lfhcp_data.store.atomic import write_bytes
from lfhcp_data.store.location import StorePath

MODEL_FORMAT = "lfhcp-hallucinator/1"
CHECKPOINT_FORMAT = "lfhcp-hallucinate-checkpoint/1"


@dataclass
class TrainingState:
    """Everything a run needs to continue exactly where it stopped.

    next_epoch: the first epoch still to train; model, optimizer: state dicts; phase1_model: the
    weights at the end of phase 1 once reached, else None; log: one dict per finished epoch;
    rng: the generator states the loop draws from (``data``: shuffles and flips, ``sample``:
    reparameterisation and Gumbel noise), uint8 tensors.
    """

    next_epoch: int
    model: dict[str, torch.Tensor]
    optimizer: dict[str, Any]
    phase1_model: dict[str, torch.Tensor] | None
    log: list[dict[str, float | int]]
    rng: dict[str, torch.Tensor]


@dataclass(frozen=True)
class TrainedModel:
    """A trained h_psi: its configuration, the final network and the network at the end of phase 1."""

    config: HallucinateConfig
    final: Hallucinator
    phase1: Hallucinator


def _save(path: StorePath, payload: dict[str, Any]) -> None:
    buffer = io.BytesIO()
    torch.save(payload, buffer)
    write_bytes(path, buffer.getvalue())


def load_tensors(data: bytes, label: str, field: str, fix: str, map_location: Any = "cpu") -> Any:
    """What ``torch.save`` wrote into ``data`` (the bytes of file ``label``), read with
    ``torch.load(..., weights_only=True)``; an InputError in one line for anything else.

    torch's own message for a refused pickle advises loading it with ``weights_only=False``, which
    would run whatever code the file holds: it is never shown. Its warnings (an unusual pickle
    protocol) are not either: the refusal is the one line.
    """
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return torch.load(io.BytesIO(data), map_location=map_location, weights_only=True)
    except pickle.UnpicklingError:
        problem = (
            "not a plain state dict: it holds objects other than tensors, numbers, strings, lists and "
            "dicts (or is no torch.save file at all), and is never unpickled"
        )
    except (RuntimeError, EOFError, OSError, ValueError):
        problem = "not a torch.save file (empty, truncated or corrupted)"
    raise InputError(label, field, problem, fix)


def _load(path: StorePath, kind: str, expected_format: str) -> dict[str, Any]:
    fix = "delete it and re-run the stage"
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise InputError(str(path), kind, f"unreadable ({exc.strerror or exc})", fix) from None
    payload = load_tensors(data, str(path), kind, fix)
    if not isinstance(payload, dict) or payload.get("format") != expected_format:
        found = payload.get("format") if isinstance(payload, dict) else type(payload).__name__
        raise InputError(
            str(path),
            "format",
            f"expected {expected_format}, found {found!r}",
            "re-run the stage that writes it",
        )
    return payload


def save_checkpoint(path: StorePath, state: TrainingState) -> None:
    """Write ``state`` to ``path`` atomically."""
    _save(path, {"format": CHECKPOINT_FORMAT, **state.__dict__})


def load_checkpoint(path: StorePath) -> TrainingState | None:
    """The state saved at ``path``, or None when there is no checkpoint yet."""
    if not path.is_file():
        return None
    payload = _load(path, "checkpoint", CHECKPOINT_FORMAT)
    return TrainingState(**{k: v for k, v in payload.items() if k != "format"})


def save_model(
    path: StorePath,
    config: HallucinateConfig,
    final: dict[str, torch.Tensor],
    phase1: dict[str, torch.Tensor],
) -> None:
    """Write the model file: the configuration (JSON types) and both state dicts."""
    cpu = {
        name: {k: v.detach().cpu() for k, v in state.items()}
        for name, state in (("state_dict", final), ("phase1_state_dict", phase1))
    }
    _save(path, {"format": MODEL_FORMAT, "config": config.model_dump(mode="json"), **cpu})


def load_model(path: StorePath, device: torch.device | str = "cpu") -> TrainedModel:
    """Read a model file onto ``device``, both networks in eval mode."""
    payload = _load(path, "model", MODEL_FORMAT)
    config = HallucinateConfig.model_validate(payload["config"])
    networks = []
    for key in ("state_dict", "phase1_state_dict"):
        network = Hallucinator.from_config(config)
        network.load_state_dict(payload[key])
        networks.append(network.to(device).eval())
    return TrainedModel(config, networks[0], networks[1])
