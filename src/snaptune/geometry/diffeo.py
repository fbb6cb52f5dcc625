r"""Diffeomorphic deformations from a stationary velocity field v (voxel units).

The deformation is the flow of v at time 1, phi = exp(v): d x / d t = v(x), x(0) = x0.
Two differentiable routes:

* :func:`scaling_and_squaring` — on the dense grid (the paper's route): u <- v / 2^K, then
  K times u <- u + u∘(id + u) (trilinear resampling), so phi = id + u;
* :func:`integrate_points` — only at the points that need it (mesh vertices, surface
  samples): classical Runge–Kutta (RK4) on the B-spline velocity evaluated at the moving
  points (:func:`snaptune.geometry.bspline.evaluate`).

The inverse map is exp(-v). Documented (and tested) range: for velocity fields with
max |v| <= 2 voxels and max |dv_i/dx_j| <= 0.35, exp(v)∘exp(-v) is the identity to
< 0.05 voxel, the Jacobian determinant of phi stays positive, and the dense and point-wise
routes agree to < 0.05 voxel. The point-wise route stays accurate for larger fields: with
the default 2 RK4 steps its deviation from a 32-step solution is 1e-5 / 9e-5 / 2e-3 voxel
at max |v| = 2 / 4 / 8 voxels (smooth fields, measured); the dense route's error grows with
the field's curvature, as trilinear resampling is only second-order.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F

from .bspline import evaluate


def _normalise(points: torch.Tensor, shape: tuple[int, int, int]) -> torch.Tensor:
    """Voxel (x, y, z) -> grid_sample coordinates in [-1, 1] (align_corners=True)."""
    d, h, w = shape
    size = torch.tensor([w - 1, h - 1, d - 1], dtype=points.dtype, device=points.device)
    return 2.0 * points / size - 1.0


def identity_grid(shape: tuple[int, int, int], dtype=torch.float32, device=None) -> torch.Tensor:
    """(D, H, W, 3) voxel coordinates (x, y, z) of every voxel."""
    zz, yy, xx = torch.meshgrid(*[torch.arange(n, dtype=dtype, device=device) for n in shape], indexing="ij")
    return torch.stack([xx, yy, zz], dim=-1)


def sample(field: torch.Tensor, points: torch.Tensor) -> torch.Tensor:
    """Trilinear values of a dense (B, C, D, H, W) field at (B, N, 3) voxel points -> (B, N, C).

    Outside the grid the border value is used.
    """
    grid = _normalise(points, field.shape[2:])[:, :, None, None, :]  # (B, N, 1, 1, 3)
    out = F.grid_sample(field, grid, mode="bilinear", padding_mode="border", align_corners=True)
    return out[:, :, :, 0, 0].transpose(1, 2)


def warp(field: torch.Tensor, displacement: torch.Tensor) -> torch.Tensor:
    """``field`` resampled at x + displacement(x): both (B, 3|C, D, H, W)."""
    shape = field.shape[2:]
    pos = identity_grid(shape, field.dtype, field.device) + displacement.permute(0, 2, 3, 4, 1)
    return F.grid_sample(field, _normalise(pos, shape), mode="bilinear", padding_mode="border", align_corners=True)


def scaling_and_squaring(velocity: torch.Tensor, steps: int = 7) -> torch.Tensor:
    """Displacement u of phi = exp(v) on the dense grid: (B, 3, D, H, W) voxels."""
    u = velocity / (2.0**steps)
    for _ in range(steps):
        u = u + warp(u, u)
    return u


def compose(u_outer: torch.Tensor, u_inner: torch.Tensor) -> torch.Tensor:
    """Displacement of (id + u_outer)∘(id + u_inner) on the dense grid."""
    return u_inner + warp(u_outer, u_inner)


def integrate_points(ctrl: torch.Tensor, spacing: int, points: torch.Tensor, steps: int = 2) -> torch.Tensor:
    """phi(points) for phi = exp(v), v the B-spline field of ``ctrl``; RK4 with ``steps`` steps.

    ``points`` is (N, 3) or (B, N, 3) in voxels; returns the same shape.
    """
    h = 1.0 / steps
    x = points
    f = lambda p: evaluate(ctrl, spacing, p)  # noqa: E731
    for _ in range(steps):
        k1 = f(x)
        k2 = f(x + 0.5 * h * k1)
        k3 = f(x + 0.5 * h * k2)
        k4 = f(x + h * k3)
        x = x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return x


def jacobian_determinant(displacement: torch.Tensor) -> torch.Tensor:
    """det(I + grad u) by central differences on the interior: (B, D-2, H-2, W-2)."""
    u = displacement
    d_dx = (u[:, :, 1:-1, 1:-1, 2:] - u[:, :, 1:-1, 1:-1, :-2]) / 2.0
    d_dy = (u[:, :, 1:-1, 2:, 1:-1] - u[:, :, 1:-1, :-2, 1:-1]) / 2.0
    d_dz = (u[:, :, 2:, 1:-1, 1:-1] - u[:, :, :-2, 1:-1, 1:-1]) / 2.0
    jac = torch.stack([d_dx, d_dy, d_dz], dim=2)  # (B, 3 comps, 3 derivs, …)
    jac = jac.permute(0, 3, 4, 5, 1, 2) + torch.eye(3, dtype=u.dtype, device=u.device)
    return torch.linalg.det(jac)
