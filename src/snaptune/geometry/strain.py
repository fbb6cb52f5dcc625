r"""Anisotropic as-rigid-as-possible strain energy of a volumetric mesh.

    Psi = mean_cells [ ||F - R||_F^2 + lambda_1 (sqrt(d^T F^T F d) - 1)^2 ]

F is the deformation gradient (deformed edges times the inverse of the template's edges),
R the rotation of its polar decomposition, d the cell's unit thickness direction in the
template. The first term vanishes exactly for rigid motions; the second penalises stretch
or compression through the thickness.

Hexahedra are evaluated at their eight *corner tetrahedra* (corner i and its three
neighbours, as in the Verdict scaled Jacobian), and a hex's energy is the mean of its
corners'; tetrahedra have one F.

Because ||F - R||^2 = ||F||^2 - 2 s + 3 with s = sum of the signed singular values (the
smallest one negated when det F < 0, as the nearest rotation then flips it), only s is
needed. It is computed without eigenvectors, so that the energy stays differentiable where
singular values repeat (F = I at rest):

* value: the eigenvalues of C = F^T F in closed form (trigonometric formula for symmetric
  3x3 matrices), sigma_k = sqrt(lambda_k), s* = sum sigma_k (signed) — no gradient;
* gradient: s is the root of  f(s) = (s^2 - I1)^2 - 4 (I2 + 2 J s) = 0, with the invariants
  I1 = tr C, I2 = (I1^2 - tr C^2) / 2, J = det F (smooth polynomials of F). One Newton step
  from the detached root, s = s* - f(s*) / f'(s*), leaves the value and carries exactly the
  implicit-function gradient ds = -(df/dF) / f'(s*), f'(s) = 8 (s p - J), p = (s^2 - I1) / 2.
"""

from __future__ import annotations

import numpy as np
import torch

from ..mesh.core import Mesh
from .quality import HEX_CORNER_NEIGHBOURS


def corner_tetrahedra(mesh: Mesh) -> tuple[np.ndarray, np.ndarray]:
    """(k, 4) node ids of every evaluation tetrahedron and (k,) the cell it belongs to."""
    tets, owner = [], []
    idx, hexes = mesh.cells_of_type("hexahedron")
    if len(idx):
        tets.append(hexes[:, HEX_CORNER_NEIGHBOURS.numpy()].reshape(-1, 4))
        owner.append(np.repeat(idx, 8))
    idx, tet = mesh.cells_of_type("tetra")
    if len(idx):
        tets.append(tet)
        owner.append(idx)
    if not tets:
        raise ValueError("strain energy needs hexahedra or tetrahedra")
    return np.concatenate(tets), np.concatenate(owner)


def edge_matrix(points: torch.Tensor, tets: torch.Tensor) -> torch.Tensor:
    """(k, 3, 3) matrices whose columns are p1 - p0, p2 - p0, p3 - p0."""
    p = points[tets]
    return (p[:, 1:] - p[:, :1]).transpose(1, 2)


def symmetric_eigenvalues(C: torch.Tensor) -> torch.Tensor:
    """Ascending eigenvalues of (k, 3, 3) symmetric matrices, closed form (no gradient)."""
    with torch.no_grad():
        q = C.diagonal(dim1=-2, dim2=-1).sum(-1) / 3.0
        off = C[:, 0, 1] ** 2 + C[:, 0, 2] ** 2 + C[:, 1, 2] ** 2
        dev = C - q[:, None, None] * torch.eye(3, dtype=C.dtype, device=C.device)
        p = ((dev.diagonal(dim1=-2, dim2=-1) ** 2).sum(-1) + 2.0 * off).div(6.0).sqrt()
        safe = p > 1e-12 * q.abs().clamp_min(1e-30)
        r = torch.where(safe, torch.linalg.det(dev / torch.where(safe, p, 1.0)[:, None, None]) / 2.0, 0.0)
        phi = torch.arccos(r.clamp(-1.0, 1.0)) / 3.0
        hi = q + 2.0 * p * torch.cos(phi)
        lo = q + 2.0 * p * torch.cos(phi + 2.0 * torch.pi / 3.0)
        return torch.stack([lo, 3.0 * q - hi - lo, hi], dim=-1)


def signed_singular_sum(F: torch.Tensor) -> torch.Tensor:
    """sum of the signed singular values of (k, 3, 3) F (= tr R^T F, R the polar rotation)."""
    C = F.transpose(1, 2) @ F
    I1 = C.diagonal(dim1=-2, dim2=-1).sum(-1)
    I2 = 0.5 * (I1 * I1 - (C * C).sum((-1, -2)))
    J = torch.linalg.det(F)
    with torch.no_grad():
        sigma = symmetric_eigenvalues(C).clamp_min(0.0).sqrt()
        s0 = sigma.sum(-1) - 2.0 * (J < 0).to(F.dtype) * sigma[:, 0]
        slope = 8.0 * (s0 * (s0 * s0 - I1) / 2.0 - J)
        slope = torch.where(slope.abs() < 1e-12, torch.full_like(slope, 1e-12), slope)
    f = (s0 * s0 - I1) ** 2 - 4.0 * (I2 + 2.0 * J * s0)
    return s0 - f / slope


def arap_and_stretch(F: torch.Tensor, d: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Per-F ||F - R||^2 and (sqrt(d^T C d) - 1)^2 for (k, 3, 3) F and (k, 3) unit d."""
    arap = (F * F).sum((-1, -2)) - 2.0 * signed_singular_sum(F) + 3.0
    Fd = F @ d[..., None]
    stretch = ((Fd * Fd).sum((-1, -2)).clamp_min(1e-20).sqrt() - 1.0) ** 2
    return arap, stretch


class StrainEnergy:
    """Psi for a fixed template: call it with deformed points (same topology, mm).

    Cells whose thickness direction is zero (no preferred direction, e.g. calcium) get only
    the ARAP term.
    """

    def __init__(self, template: Mesh, lambda_1: float = 10.0, dtype=torch.float32, device=None):
        tets, owner = corner_tetrahedra(template)
        self.lambda_1 = float(lambda_1)
        self.n_cells = template.n_cells
        self.tets = torch.as_tensor(tets, device=device)
        self.owner = torch.as_tensor(owner, device=device)
        rest = torch.as_tensor(template.points, dtype=torch.float64, device=device)
        self.rest_inverse = torch.linalg.inv(edge_matrix(rest, self.tets)).to(dtype)
        d = torch.as_tensor(template.thickness_dir[owner], dtype=dtype, device=device)
        self.has_direction = (d.norm(dim=-1) > 0.5).to(dtype)
        self.direction = d
        self.weight = 1.0 / torch.bincount(self.owner, minlength=self.n_cells).clamp_min(1).to(dtype)[self.owner]

    def per_cell(self, points: torch.Tensor) -> torch.Tensor:
        """(n_cells,) energy of every cell."""
        F = edge_matrix(points, self.tets) @ self.rest_inverse
        arap, stretch = arap_and_stretch(F, self.direction)
        energy = (arap + self.lambda_1 * self.has_direction * stretch) * self.weight
        return torch.zeros(self.n_cells, dtype=energy.dtype, device=energy.device).index_add(0, self.owner, energy)

    def __call__(self, points: torch.Tensor) -> torch.Tensor:
        return self.per_cell(points).mean()
