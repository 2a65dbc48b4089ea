"""Batched Cholesky factorisation and solves of the decoder's band Hessians.

The Hessians (B, n, n), n = 2F, are band matrices of half-bandwidth 6 (see ``objective``), given
in LAPACK's lower band storage column by column and flattened: ``bands[b, 7 m + r] = H_b[m + r, m]``,
(B, 7 n). Read as a Fortran-ordered (7, n B) array that is one block-diagonal band matrix, which on
the CPU a single call to LAPACK's band Cholesky (``dpbtrf``, ``dpbtrs`` through scipy) factorises in
place, on the tensor's own memory, and its cost grows with the band, not with n^3; on the CPU
``torch.linalg.cholesky`` of the dense (B, n, n) batch loops over the batch and pays a dense
factorisation per sample. On other devices (CUDA) the bands are expanded to dense matrices and
factorised by ``torch.linalg.cholesky_ex``, which is batched there.

A factor is the band factor (B, 7 n) on the CPU and the dense lower factor (B, n, n) elsewhere.
Everything here is float64 and carries no autograd graph.
"""

from __future__ import annotations

import torch
from scipy.linalg import lapack

BANDS = 7
"""Rows of the band storage: the diagonal and six sub-diagonals."""


def uses_dense(device: torch.device) -> bool:
    """Whether factors on this device are dense (every device but the CPU)."""
    return device.type != "cpu"


def dense_from_bands(bands: torch.Tensor) -> torch.Tensor:
    """The symmetric matrices (B, n, n) of flattened band storage bands (B, 7 n)."""
    batch = bands.shape[0]
    per_column = bands.reshape(batch, -1, BANDS)
    n = per_column.shape[1]
    lower = torch.zeros(batch, n, n, dtype=bands.dtype, device=bands.device)
    for r in range(BANDS):
        lower.diagonal(-r, dim1=1, dim2=2).copy_(per_column[:, : n - r, r])
    return lower + torch.tril(lower, -1).transpose(1, 2)


def _lapack_view(bands: torch.Tensor):
    """The (7, n B) Fortran-ordered numpy view of contiguous bands (B, 7 n) that LAPACK reads."""
    return bands.reshape(-1, BANDS).numpy().T


def _band_cholesky(bands: torch.Tensor) -> torch.Tensor:
    """LAPACK band Cholesky of every sample at once, in place; a sample that is not positive
    definite gets the identity's factor and is flagged. bands (B, 7 n) contiguous -> ok (B,) bool.

    dpbtrf works column by column (the unblocked code, as the bandwidth is below its block size),
    so when it stops at a failed column, the samples before it are factorised and those after it
    untouched: the failed sample becomes the identity and the factorisation resumes after it.
    """
    batch = bands.shape[0]
    n = bands.shape[1] // BANDS
    ok = torch.ones(batch, dtype=torch.bool)
    start = 0
    while start < batch:
        _, info = lapack.dpbtrf(_lapack_view(bands[start:]), lower=1, overwrite_ab=1)
        if info == 0:
            break
        if info < 0:
            raise RuntimeError(f"dpbtrf rejected argument {-info}; the band storage is malformed")
        bad = start + (info - 1) // n
        ok[bad] = False
        bands[bad] = 0.0
        bands[bad, ::BANDS] = 1.0
        start = bad + 1
    return ok


def factorize(bands: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Cholesky factors of the matrices in flattened band storage bands (B, 7 n), float64.

    On the CPU the factorisation overwrites bands (the caller hands over a fresh tensor). Returns
    the factor ((B, 7 n) on the CPU, (B, n, n) elsewhere) and ok (B,) bool, False where a matrix
    was not numerically positive definite (its factor is then the identity's).
    """
    if not uses_dense(bands.device):
        bands = bands.contiguous()
        if bands.shape[0] == 0:
            return bands, torch.ones(0, dtype=torch.bool)
        return bands, _band_cholesky(bands)
    factor, info = torch.linalg.cholesky_ex(dense_from_bands(bands))
    ok = info == 0
    eye = torch.eye(factor.shape[-1], dtype=bands.dtype, device=bands.device)
    return torch.where(ok[:, None, None], factor, eye), ok


def solve(factor: torch.Tensor, rhs: torch.Tensor) -> torch.Tensor:
    """H^-1 rhs for factors from ``factorize``: factor (B, 7 n) or (B, n, n), rhs (B, n) -> (B, n)."""
    if rhs.shape[0] == 0:
        return rhs.clone()
    if not uses_dense(rhs.device):
        x = rhs.contiguous().clone()
        _, info = lapack.dpbtrs(
            _lapack_view(factor.contiguous()), x.reshape(-1, 1).numpy(), lower=1, overwrite_b=1
        )
        if info != 0:
            raise RuntimeError(f"dpbtrs rejected argument {-info}; the band storage is malformed")
        return x
    return torch.cholesky_solve(rhs[..., None], factor)[..., 0]
