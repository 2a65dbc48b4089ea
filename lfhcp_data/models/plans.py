"""Plans as the network sees them: the window arrays h_psi and its losses need, as tensors."""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np
import torch


@dataclass(frozen=True)
class Plans:
    """B windows in the robot frame of their base pose (the ``window`` stage's arrays).

    encoder (B, 249, 4): x, y, vx, vy at offsets -8 ... 240, the network's input;
    plan_pos (B, 233, 2) m and plan_vel (B, 233, 2) m/s: the plan p, the reconstruction target;
    reference_pts (B, 34, 2) m: the decoder's reference points.
    """

    encoder: torch.Tensor
    plan_pos: torch.Tensor
    plan_vel: torch.Tensor
    reference_pts: torch.Tensor

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray], device: torch.device | str = "cpu") -> Plans:
        """Float32 tensors on ``device`` from arrays named like the fields."""
        return cls(
            **{
                f.name: torch.as_tensor(
                    np.ascontiguousarray(arrays[f.name]), dtype=torch.float32, device=device
                )
                for f in fields(cls)
            }
        )

    def __len__(self) -> int:
        return self.encoder.shape[0]

    def take(self, index: torch.Tensor) -> Plans:
        """The windows at ``index`` (K,) int64, in that order."""
        index = index.to(self.encoder.device)
        return Plans(*(getattr(self, f.name).index_select(0, index) for f in fields(self)))

    def flipped(self, flip: torch.Tensor) -> Plans:
        """Mirror the windows where flip (B,) bool is set: y -> -y and vy -> -vy everywhere.

        The public code's augmentation: the mirror image of a plan is as plausible as the plan.
        """
        sign = torch.where(flip.to(self.encoder.device), -1.0, 1.0)[:, None]  # (B, 1)
        encoder = self.encoder.clone()
        encoder[..., 1] *= sign
        encoder[..., 3] *= sign

        def mirror(xy: torch.Tensor) -> torch.Tensor:
            return torch.stack((xy[..., 0], xy[..., 1] * sign), dim=-1)

        return Plans(encoder, mirror(self.plan_pos), mirror(self.plan_vel), mirror(self.reference_pts))
