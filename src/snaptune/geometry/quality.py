"""Element quality metrics (Verdict definitions, as VTK's ``vtkMeshQuality`` computes them).

All functions are vectorised over cells: they take an (n, k, 3) tensor of corner
coordinates (VTK / Abaqus node order) and return an (n,) tensor. They are pure and
differentiable almost everywhere, so they can also serve as losses. Lengths are in the
units of the input (mm); angles in degrees.

Hexahedron scaled Jacobian
    For each corner i with edge vectors e1, e2, e3 to its three neighbours (right-handed),
    J_i = det[e1 e2 e3] / (|e1| |e2| |e3|); at the centre the same with the principal axes
    X1 = (p1-p0)+(p2-p3)+(p5-p4)+(p6-p7), X2 = (p3-p0)+(p2-p1)+(p7-p4)+(p6-p5),
    X3 = (p4-p0)+(p5-p1)+(p6-p2)+(p7-p3). The metric is min over the nine. 1 for a
    parallelepiped with right angles, <= 0 for an inverted corner.
Hexahedron skew
    max(|x1·x2|, |x1·x3|, |x2·x3|) with x_k = X_k/|X_k|; 0 for a box, -> 1 when sheared flat.
Tetrahedron scaled Jacobian
    sqrt(2) · det[L3, L2×L0] / max(|L0||L2||L3|, |L0||L1||L4|, |L1||L2||L5|, |L3||L4||L5|),
    L0 = p1-p0, L1 = p2-p1, L2 = p0-p2, L3 = p3-p0, L4 = p3-p1, L5 = p3-p2;
    1 for the regular tetrahedron.
Tetrahedron minimum dihedral angle
    the smallest of the six angles between adjacent faces, in degrees (70.53° regular).
"""

from __future__ import annotations

import math

import torch

#: for each hex corner: the corner and its three neighbours in right-handed order
HEX_CORNER_NEIGHBOURS = torch.tensor(
    [[0, 1, 3, 4], [1, 2, 0, 5], [2, 3, 1, 6], [3, 0, 2, 7], [4, 7, 5, 0], [5, 4, 6, 1], [6, 5, 7, 2], [7, 6, 4, 3]]
)
_EPS = 1e-30


def _unit(v: torch.Tensor) -> torch.Tensor:
    return v / v.norm(dim=-1, keepdim=True).clamp_min(_EPS)


def hex_principal_axes(corners: torch.Tensor) -> torch.Tensor:
    """(n, 8, 3) corners -> (n, 3, 3) principal axes X1, X2, X3 (rows), not normalised."""
    p = corners
    x1 = (p[:, 1] - p[:, 0]) + (p[:, 2] - p[:, 3]) + (p[:, 5] - p[:, 4]) + (p[:, 6] - p[:, 7])
    x2 = (p[:, 3] - p[:, 0]) + (p[:, 2] - p[:, 1]) + (p[:, 7] - p[:, 4]) + (p[:, 6] - p[:, 5])
    x3 = (p[:, 4] - p[:, 0]) + (p[:, 5] - p[:, 1]) + (p[:, 6] - p[:, 2]) + (p[:, 7] - p[:, 3])
    return torch.stack([x1, x2, x3], dim=1)


def hex_scaled_jacobian(corners: torch.Tensor) -> torch.Tensor:
    """Verdict hex scaled Jacobian of (n, 8, 3) corners -> (n,), in [-1, 1]."""
    idx = HEX_CORNER_NEIGHBOURS.to(corners.device)
    base = corners[:, idx[:, 0]]  # (n, 8, 3)
    edges = corners[:, idx[:, 1:]] - base[:, :, None]  # (n, 8, 3 edges, 3)
    nodal = torch.linalg.det(_unit(edges))  # (n, 8)
    centre = torch.linalg.det(_unit(hex_principal_axes(corners)))  # (n,)
    sj = torch.cat([nodal, centre[:, None]], dim=1).min(dim=1).values
    return sj.clamp(-1.0, 1.0)


def hex_skew(corners: torch.Tensor) -> torch.Tensor:
    """Verdict hex skew of (n, 8, 3) corners -> (n,), in [0, 1]."""
    axes = hex_principal_axes(corners)
    length = axes.norm(dim=-1)
    x = _unit(axes)
    dots = torch.stack(
        [(x[:, 0] * x[:, 1]).sum(-1), (x[:, 0] * x[:, 2]).sum(-1), (x[:, 1] * x[:, 2]).sum(-1)], dim=1
    ).abs()
    skew = dots.max(dim=1).values
    return torch.where(length.min(dim=1).values <= _EPS, torch.zeros_like(skew), skew)


def tet_scaled_jacobian(corners: torch.Tensor) -> torch.Tensor:
    """Verdict tetra scaled Jacobian of (n, 4, 3) corners -> (n,)."""
    p0, p1, p2, p3 = corners.unbind(dim=1)
    l0, l1, l2, l3, l4, l5 = p1 - p0, p2 - p1, p0 - p2, p3 - p0, p3 - p1, p3 - p2
    n0, n1, n2, n3, n4, n5 = (v.norm(dim=-1) for v in (l0, l1, l2, l3, l4, l5))
    jac = (torch.linalg.cross(l2, l0) * l3).sum(-1)
    lam = torch.stack([n0 * n2 * n3, n0 * n1 * n4, n1 * n2 * n5, n3 * n4 * n5, jac.abs()], dim=1).max(dim=1).values
    return torch.where(lam > _EPS, jac * math.sqrt(2.0) / lam.clamp_min(_EPS), torch.zeros_like(jac))


def tet_min_dihedral_angle(corners: torch.Tensor) -> torch.Tensor:
    """Smallest dihedral angle (degrees) of (n, 4, 3) corners -> (n,).

    The dihedral angle along edge (a, b) between faces (a, b, c) and (a, b, d) is the angle
    between the components of (c - a) and (d - a) orthogonal to the edge.
    """
    pairs = [(0, 1, 2, 3), (0, 2, 1, 3), (0, 3, 1, 2), (1, 2, 0, 3), (1, 3, 0, 2), (2, 3, 0, 1)]
    angles = []
    for a, b, c, d in pairs:
        e = _unit(corners[:, b] - corners[:, a])
        u = corners[:, c] - corners[:, a]
        v = corners[:, d] - corners[:, a]
        u = _unit(u - (u * e).sum(-1, keepdim=True) * e)
        v = _unit(v - (v * e).sum(-1, keepdim=True) * e)
        angles.append(torch.rad2deg(torch.arccos((u * v).sum(-1).clamp(-1.0, 1.0))))
    return torch.stack(angles, dim=1).min(dim=1).values
