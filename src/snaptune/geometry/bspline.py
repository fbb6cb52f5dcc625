r"""Cubic B-spline interpolation of control-point values (voxel units).

With control index c at voxel coordinate (c - 1)·s (see :class:`~.grid.ControlGrid`), a
position x (voxels) has u = x / s, i = floor(u), t = u - i, and the value

    f(x) = sum_{k=0..3} w_k(t) P[i + k],
    w_0 = (1-t)^3/6,  w_1 = (3t^3 - 6t^2 + 4)/6,  w_2 = (-3t^3 + 3t^2 + 3t + 1)/6,  w_3 = t^3/6

per axis, the 3-D value being the tensor product. Two ways to evaluate it:

* :func:`upsample` — the dense field on the whole crop by three separable 1-D passes (one
  small banded matrix per axis), exact and far cheaper than a 3-D transposed convolution;
* :func:`evaluate` — the field at arbitrary points by gathering the 4×4×4 supporting control
  values; only the points that need it (vertices, surface samples) are touched.

Both are differentiable with respect to the control values and (``evaluate``) the points.
Fields are (B, 3, D, H, W) tensors whose channels are the (x, y, z) components in voxels.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import torch


def bspline_weights(t: torch.Tensor) -> torch.Tensor:
    """(…,) fractional positions -> (…, 4) cubic B-spline weights (they sum to 1)."""
    t2, t3 = t * t, t * t * t
    return torch.stack(
        [(1 - t) ** 3 / 6.0, (3 * t3 - 6 * t2 + 4) / 6.0, (-3 * t3 + 3 * t2 + 3 * t + 1) / 6.0, t3 / 6.0], dim=-1
    )


@functools.lru_cache(maxsize=32)
def _axis_matrix_np(n: int, n_ctrl: int, spacing: int) -> np.ndarray:
    x = np.arange(n, dtype=np.float64) / spacing
    i = np.floor(x).astype(int)
    w = bspline_weights(torch.from_numpy(x - i)).numpy()
    m = np.zeros((n, n_ctrl))
    for k in range(4):
        m[np.arange(n), i + k] = w[:, k]
    return m


def axis_matrix(n: int, n_ctrl: int, spacing: int, dtype=torch.float32, device=None) -> torch.Tensor:
    """(n, n_ctrl) matrix taking control values to the n voxel values along one axis."""
    return torch.as_tensor(_axis_matrix_np(n, n_ctrl, spacing), dtype=dtype, device=device)


def upsample(ctrl: torch.Tensor, spacing: int, shape: tuple[int, int, int]) -> torch.Tensor:
    """Dense field (B, C, D, H, W) on an image of ``shape`` from control values (B, C, cd, ch, cw)."""
    d, h, w = shape
    mz = axis_matrix(d, ctrl.shape[2], spacing, ctrl.dtype, ctrl.device)
    my = axis_matrix(h, ctrl.shape[3], spacing, ctrl.dtype, ctrl.device)
    mx = axis_matrix(w, ctrl.shape[4], spacing, ctrl.dtype, ctrl.device)
    out = torch.matmul(ctrl, mx.T)  # (B, C, cd, ch, W)
    out = torch.matmul(my, out)  # (B, C, cd, H, W): my (H, ch) @ (…, ch, W)
    out = torch.einsum("zc,bkcyx->bkzyx", mz, out)
    return out


def bspline_derivatives(t: torch.Tensor) -> torch.Tensor:
    """(…,) fractional positions -> (…, 4) derivatives d w_k / d t."""
    t2 = t * t
    return torch.stack([-((1 - t) ** 2) / 2.0, (3 * t2 - 4 * t) / 2.0, (-3 * t2 + 2 * t + 1) / 2.0, t2 / 2.0], dim=-1)


@functools.lru_cache(maxsize=32)
def _offsets(ch: int, cw: int) -> torch.Tensor:
    k = torch.arange(4)
    return ((k[:, None, None] * ch + k[None, :, None]) * cw + k[None, None, :]).flatten()


def _support(ctrl_shape, spacing: int, points: torch.Tensor):
    """Flat indices (B, N, 64) of the supporting control points ((z, y, x) order, x fastest)
    and the fractional positions t (B, N, 3)."""
    cd, ch, cw = ctrl_shape
    u = points / spacing
    base = torch.floor(u).long()
    base = torch.stack([base[..., 0].clamp(0, cw - 4), base[..., 1].clamp(0, ch - 4), base[..., 2].clamp(0, cd - 4)], -1)
    t = u - base.to(u.dtype)
    corner = (base[..., 2] * ch + base[..., 1]) * cw + base[..., 0]
    return corner[..., None] + _offsets(ch, cw).to(points.device), t


def _outer64(w: torch.Tensor) -> torch.Tensor:
    """(…, 3, 4) per-axis weights (x, y, z) -> (…, 64) tensor-product weights, (z, y, x) order."""
    return (w[..., 2, :, None, None] * w[..., 1, None, :, None] * w[..., 0, None, None, :]).flatten(-3)


class _Evaluate(torch.autograd.Function):
    """B-spline values at points with a hand-written backward (one gather, one scatter)."""

    @staticmethod
    def forward(ctx, ctrl, points, spacing):
        b, c = ctrl.shape[:2]
        flat, t = _support(ctrl.shape[2:], spacing, points)
        values = ctrl.reshape(b, c, -1).gather(2, flat.reshape(b, 1, -1).expand(b, c, -1)).reshape(b, c, *flat.shape[1:])
        w = bspline_weights(t)  # (B, N, 3, 4)
        w64 = _outer64(w)
        ctx.save_for_backward(flat, t, values, w, w64)
        ctx.spacing, ctx.ctrl_shape = spacing, ctrl.shape
        return torch.einsum("bcnk,bnk->bnc", values, w64)

    @staticmethod
    def backward(ctx, grad_out):
        flat, t, values, w, w64 = ctx.saved_tensors
        b, c = ctx.ctrl_shape[:2]
        grad_ctrl = grad_points = None
        if ctx.needs_input_grad[0]:
            contrib = torch.einsum("bnc,bnk->bcnk", grad_out, w64).reshape(b, c, -1)
            grad_ctrl = grad_out.new_zeros(b, c, math.prod(ctx.ctrl_shape[2:]))
            grad_ctrl.scatter_add_(2, flat.reshape(b, 1, -1).expand(b, c, -1), contrib)
            grad_ctrl = grad_ctrl.reshape(ctx.ctrl_shape)
        if ctx.needs_input_grad[1]:
            g = torch.einsum("bnc,bcnk->bnk", grad_out, values).unflatten(-1, (4, 4, 4))  # (B, N, z, y, x)
            d = bspline_derivatives(t) / ctx.spacing  # (B, N, 3, 4)
            wx, wy, wz = w.unbind(-2)
            dx, dy, dz = d.unbind(-2)
            gz = torch.einsum("bnzyx,bnz->bnyx", g, wz)
            grad_x = torch.einsum("bnyx,bny,bnx->bn", gz, wy, dx)
            grad_y = torch.einsum("bnyx,bny,bnx->bn", gz, dy, wx)
            gzy = torch.einsum("bnzyx,bny,bnx->bnz", g, wy, wx)
            grad_points = torch.stack([grad_x, grad_y, (gzy * dz).sum(-1)], dim=-1)
        return grad_ctrl, grad_points, None


def evaluate(ctrl: torch.Tensor, spacing: int, points: torch.Tensor) -> torch.Tensor:
    """Field values at ``points`` (B, N, 3) or (N, 3), voxel (x, y, z) -> (B, N, C) ((N, C) for B = 1).

    Points outside the crop use the outermost four control points of each axis (the cubic
    pieces extend polynomially), so slightly outside positions stay smooth. Differentiable
    in ``ctrl`` and ``points`` (first derivatives).
    """
    squeeze = points.dim() == 2 and ctrl.shape[0] == 1
    if points.dim() == 2:
        points = points.unsqueeze(0).expand(ctrl.shape[0], -1, -1)
    out = _Evaluate.apply(ctrl, points, spacing)
    return out[0] if squeeze else out
