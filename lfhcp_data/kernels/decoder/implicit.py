"""Gradients of the decoder's solution by implicit differentiation, not by unrolling the iterations.

At the minimiser x*(theta) the gradient g(x*, theta) vanishes, so dx*/dtheta = -H^-1 dg/dtheta with
H the Hessian of x*'s piece. We write the solution as ``x* + delta`` with delta = -H^-1 g(x*, theta)
treated as zero in value (g vanishes at the minimiser) but not in derivative: d delta / d theta =
-H^-1 dg/dtheta is exactly the implicit derivative. Backward costs one solve with the saved
Cholesky factor of H; the forward pass solves nothing.
"""

from __future__ import annotations

from typing import Any

import torch
from torch.autograd.function import once_differentiable

from lfhcp_data.kernels.decoder import linalg


class NewtonCorrection(torch.autograd.Function):
    """delta = -H^-1 g for the free control points, with H given by its Cholesky factor.

    forward(grad (B, 2F), factor) returns zeros (B, 2F): grad is the objective's gradient at its
    minimiser, zero up to rounding; backward maps the incoming gradient v (B, 2F) to -H^-1 v (H is
    symmetric). factor is a ``linalg`` factor and gets no gradient.
    """

    @staticmethod
    def forward(ctx: Any, grad: torch.Tensor, factor: torch.Tensor) -> torch.Tensor:
        ctx.save_for_backward(factor)
        return torch.zeros_like(grad)

    @staticmethod
    @once_differentiable
    def backward(ctx: Any, out_grad: torch.Tensor) -> tuple[torch.Tensor, None]:
        (factor,) = ctx.saved_tensors
        return -linalg.solve(factor, out_grad.to(factor.dtype)), None
