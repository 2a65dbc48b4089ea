"""The obstacle terms of the decoder's collision cost: direction d, projection p and clearance clr.

For obstacle j and control point i the public code (``LfH/solver.py``) penalises
``max(0, clr_ij - (<Q_i, d_ij> - p_ij))^2`` with

- d_ij the unit vector from the obstacle centre c_ij to the reference point i (not the control
  point, so the term is linear in Q);
- p_ij = (<c_ij, d_ij> + r_j) * m_ij, the projection of the obstacle's surface point along d_ij,
  scaled by the presence mask m_ij;
- clr_ij = clearance, unscaled by the mask;

all three zero unless the term is switched on. A term is on where the straight-line initial guess
(reference start to end, equally spaced) lies within (r_j + clearance) * m_ij of the centre.
Time-varying centres (B, N, C, 2) give one centre per control point; static ones are broadcast
over i. Obstacles are circles, so the public code's "radius along the direction" (its ellipse
formula with both semi-axes r_j) is |r_j|.

Only switched-on terms matter, and they are few (a one-hot obstacle has at most one), so the
batch keeps them as a padded list of K slots, K the largest count in the batch: slot t of a sample
is the term of obstacle j at control point ``point[t]``; empty slots have d = 0 and offset 0, a
hinge that is identically zero.

Two choices differ from the public code, both on sets of measure zero where it is degenerate:

- where a reference point is within ``COINCIDENT`` (1e-6 m, the public code's ``EPS``) of the
  centre, d_ij is undefined. The public code then divides by its clamp, giving a vector shorter
  than 1 and a projection near 1e6 m: a huge, ill-conditioned term. We use a unit vector instead:
  from the centre towards the straight-line point i (the side the initial guess already lies on)
  if that point is farther than ``COINCIDENT`` from the centre, else +y. No gradient flows through
  this fallback direction.
- the public code switches a term on where the straight-line point coincides with the centre even
  when m_ij = 0 (its radius along a zero direction is 1e6). Presence 0 means absent, so here a term
  needs m_ij > 0.
"""

from __future__ import annotations

from functools import lru_cache
from typing import NamedTuple

import torch

COINCIDENT = 1e-6
"""Distance (m) below which a reference point counts as on the obstacle centre."""


class Terms(NamedTuple):
    """The switched-on collision terms of a batch, K slots per sample.

    direction (B, K, 2): the unit vectors d (zero in empty slots); offset (B, K): clr + p in m, so
    that the hinge is offset - <Q[point], d>; point (B, K) int64: the control point of each slot.
    """

    direction: torch.Tensor
    offset: torch.Tensor
    point: torch.Tensor


@lru_cache(maxsize=16)
def _fractions(n_control: int, dtype: torch.dtype, device: torch.device) -> torch.Tensor:
    """0 ... 1 in n_control equal steps, shaped (1, n_control, 1)."""
    return torch.linspace(0.0, 1.0, n_control, dtype=dtype, device=device)[None, :, None]


def straight_line(reference_pts: torch.Tensor) -> torch.Tensor:
    """The initial guess: C equally spaced points from the first to the last reference point.

    reference_pts (B, C, 2) -> (B, C, 2).
    """
    fraction = _fractions(reference_pts.shape[1], reference_pts.dtype, reference_pts.device)
    start = reference_pts[:, :1]
    return torch.addcmul(start, fraction, reference_pts[:, -1:] - start)


def _unit_or(vectors: torch.Tensor, fallback: torch.Tensor) -> torch.Tensor:
    """Normalise vectors (..., 2) longer than ``COINCIDENT``; elsewhere take fallback (..., 2).

    The square root only sees lengths above the threshold, so no NaN reaches the gradient.
    """
    squared = (vectors[..., 0] ** 2 + vectors[..., 1] ** 2)[..., None]
    long_enough = squared > COINCIDENT**2
    length = torch.sqrt(torch.where(long_enough, squared, torch.ones_like(squared)))
    return torch.where(long_enough, vectors / length, fallback)


def _switched_on_slots(on: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Pack the True entries of each row of on (B, L) into K = max row count slots, in row order.

    Returns index (B, K) int64 into the row (0 in empty slots) and filled (B, K) bool.
    """
    batch = on.shape[0]
    rows, cols = on.nonzero(as_tuple=True)
    count = torch.bincount(rows, minlength=batch)
    slots = int(count.max()) if rows.numel() else 0
    first = torch.cumsum(count, dim=0) - count
    slot = torch.arange(rows.numel(), device=on.device) - first[rows]
    index = torch.zeros(batch, slots, dtype=torch.int64, device=on.device)
    index[rows, slot] = cols
    filled = torch.arange(slots, device=on.device)[None] < count[:, None]
    return index, filled


def obstacle_terms(
    reference_pts: torch.Tensor,
    centres: torch.Tensor,
    radii: torch.Tensor,
    presence: torch.Tensor,
    clearance: float,
) -> Terms:
    """Build the switched-on terms d and clr + p, as the public code does.

    reference_pts (B, C, 2) m; centres (B, N, 2) m, or (B, N, C, 2) for one centre per control
    point; radii (B, N) m; presence (B, N, C) in [0, 1]; clearance in m. Differentiable in
    reference_pts, centres, radii and presence; the on/off switch is a step function and carries no
    gradient.
    """
    n_control = presence.shape[2]
    line = straight_line(reference_pts)
    with torch.no_grad():
        # Components made contiguous first: broadcasting strided views is slower.
        line_x, line_y = (line[..., axis].contiguous()[:, None, :] for axis in (0, 1))  # (B, 1, C)
        if centres.dim() == 4:
            centre_x, centre_y = (centres[..., axis].contiguous() for axis in (0, 1))  # (B, N, C)
        else:
            centre_x, centre_y = (centres[..., axis].contiguous()[:, :, None] for axis in (0, 1))
        gap_x = line_x - centre_x  # (B, N, C)
        gap_y = line_y - centre_y
        reach = (torch.abs(radii)[:, :, None] + clearance) * presence
        on = (torch.addcmul(gap_x * gap_x, gap_y, gap_y) <= reach * reach) & (presence > 0)
        index, filled = _switched_on_slots(on.flatten(1))
        point = index % n_control
        obstacle = index // n_control
        slot_gap = torch.stack((gap_x.flatten(1).gather(1, index), gap_y.flatten(1).gather(1, index)), dim=-1)
        up = torch.zeros_like(slot_gap)
        up[..., 1] = 1.0
        fallback = _unit_or(slot_gap, up)

    if centres.dim() == 4:
        centre = centres.flatten(1, 2).gather(1, index[..., None].expand(-1, -1, 2))
    else:
        centre = centres.gather(1, obstacle[..., None].expand(-1, -1, 2))
    reference = reference_pts.gather(1, point[..., None].expand(-1, -1, 2))
    radius = torch.abs(radii).gather(1, obstacle)
    mask = presence.flatten(1).gather(1, index)
    direction = _unit_or(reference - centre, fallback)
    projection = (torch.sum(centre * direction, dim=-1) + radius) * mask
    weight = filled.to(reference_pts.dtype)
    return Terms(direction * weight[..., None], (clearance + projection) * weight, point)
