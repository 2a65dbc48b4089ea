"""Training figures of h_psi: every logged loss term per epoch, the phase boundary and tau."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from lfhcp_data.report.png import new_figure, png_bytes


def loss_curves_png(
    epoch: np.ndarray, losses: Mapping[str, np.ndarray], phase: np.ndarray, tau: np.ndarray, dpi: int
) -> bytes:
    """Loss terms against epoch, log scale, with phase 2 shaded and tau on a second axis.

    epoch (E,) int; losses: name -> (E,) float per-epoch mean; phase (E,) int 1 or 2; tau (E,)
    Gumbel-softmax temperature, NaN in phase 1.
    """
    fig = new_figure(7.0, 4.6)
    ax = fig.add_subplot()
    for name, values in losses.items():
        v = np.asarray(values, dtype=np.float64)
        ax.plot(epoch, np.where(v > 0, v, np.nan), label=name, linewidth=1.2)
    phase2 = epoch[phase == 2]
    if len(phase2):
        ax.axvspan(phase2.min() - 0.5, phase2.max() + 0.5, color="0.9", zorder=0, label="phase 2 (when)")
    if np.isfinite(tau).any():
        twin = ax.twinx()
        twin.plot(epoch, tau, color="k", linestyle=":", linewidth=1, label="tau")
        twin.set_yscale("log")
        twin.set_ylabel("tau (Gumbel-softmax)")
    if any(np.nanmax(np.asarray(v, np.float64), initial=0) > 0 for v in losses.values()):
        ax.set_yscale("log")
    ax.set_xlabel("epoch")
    ax.set_ylabel("loss (per-epoch mean)")
    ax.grid(True, alpha=0.3)
    fig.legend(loc="outside lower center", ncols=4, fontsize="small")
    return png_bytes(fig, dpi)
