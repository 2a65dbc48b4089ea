"""The planner's per-scan CNN, max-pooled over beams, at a fraction of autograd's cost on a CPU.

The public encoder (``LfD_2D/models.py:52-58``) is ``Conv1d(1, C1, K, pad K//2) ReLU ... Conv1d(.., Cn,
K, pad K//2) ReLU AdaptiveMaxPool1d(1)``. Each pooled feature (scan m, channel c) is the last layer's
value at one beam b*(m, c): the rest of the (M, Cn, 720) activations, hundreds of MB at batch 512,
carry no gradient, yet autograd stores them and runs their backward. Here instead:

1. b* comes from the whole CNN without gradients, in chunks of ``CPU_CHUNK`` scans (so a chunk's
   activations stay in cache);
2. each feature is recomputed, with gradients, from its receptive field alone: the 1 + sum(K_i - 1)
   beams around b*, layer by layer without padding, zeroing the positions that lie outside the
   scan (the zero padding the full CNN sees there).

ReLU and max commute, so the result equals the public module's output, and its gradients equal
autograd's through the public module, up to float rounding (the same sums in another order);
a tie for the maximum goes to the first beam, as the max-pool's does. On one core of the
development machine (batch 512, L = 5) the encoder's forward and backward take about 0.4 s
instead of 3.2 s.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
import torch.nn.functional as F
from torch import nn

CPU_CHUNK = 128  # scans per chunk of the gradient-free pass on a CPU; a GPU takes the batch at once


def _argmax_beams(convs: Sequence[nn.Conv1d], scans: torch.Tensor) -> torch.Tensor:
    """(M, Cn) int64: the beam of each last-layer channel's maximum, scans (M, W) m."""
    chunk = len(scans) if scans.is_cuda else CPU_CHUNK
    beams = torch.empty(len(scans), convs[-1].out_channels, dtype=torch.long, device=scans.device)
    with torch.no_grad():
        for start in range(0, len(scans), chunk):
            h = scans[start : start + chunk].unsqueeze(1)
            for i, conv in enumerate(convs):
                h = F.conv1d(h, conv.weight, conv.bias, padding=conv.padding)
                if i < len(convs) - 1:
                    h = torch.relu(h)
            beams[start : start + chunk] = h.argmax(-1)
    return beams


def pooled_features(convs: Sequence[nn.Conv1d], scans: torch.Tensor) -> torch.Tensor:
    """max over beams of ReLU(CNN(scans)): scans (M, W) float32 m -> (M, Cn) features.

    ``convs``: the Conv1d layers in order (odd kernels, padding kernel // 2, ReLU between them).
    """
    m, width = scans.shape
    channels = convs[-1].out_channels
    beams = _argmax_beams(convs, scans)
    pads = [conv.kernel_size[0] // 2 for conv in convs]
    reach = sum(pads)
    offsets = torch.arange(-reach, reach + 1, device=scans.device)
    position = beams.unsqueeze(-1) + offsets  # (M, Cn, R) beam of each receptive-field entry
    inside = (position >= 0) & (position < width)
    h = scans.gather(1, position.clamp(0, width - 1).view(m, -1)).view(m * channels, 1, -1)
    h = h * inside.view(m * channels, 1, -1)
    for conv, pad in zip(convs[:-1], pads[:-1]):
        h = torch.relu(F.conv1d(h, conv.weight, conv.bias))
        kept = slice(pad, position.shape[-1] - pad)
        position, inside = position[..., kept], inside[..., kept]
        h = h * inside.view(m * channels, 1, -1)  # the full CNN's zero padding beyond the scan's ends
    last = convs[-1]
    h = h.view(m, channels, last.in_channels, last.kernel_size[0])
    out = torch.einsum("mcik,cik->mc", h, last.weight)
    return torch.relu(out if last.bias is None else out + last.bias)
