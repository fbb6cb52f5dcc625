r"""Smoothness regularisers: bending energy of a field and surface terms on base triangles.

Bending energy (the "smooth" baseline, classic B-spline registration), of a vector field u
on a regular grid (B, 3, D, H, W) with grid spacing h:

    E_bend = mean over interior points and components of
             u_xx^2 + u_yy^2 + u_zz^2 + 2 (u_xy^2 + u_xz^2 + u_yz^2)

(second derivatives by central differences; zero for every affine field).

Surface regularisers for the pseudo-labeler, on the triangles of the base surfaces, all
measured against the template so that they vanish on it and are invariant to rigid motion:

* normal consistency: mean over interior edges of (cos_ref - cos)^2, cos the cosine between
  the normals of the two triangles sharing the edge;
* uniform Laplacian: mean over vertices of (|L x|_i - |L x_ref|_i)^2, L x_i = x_i - mean of
  the neighbours of i (the Laplacian's length is rotation invariant, its direction is not);
* edge correspondence (method.md §5): mean over edges of
  (|e_ref| / max|e_ref| - |e| / max|e|)^2.
"""

from __future__ import annotations

import numpy as np
import torch


def bending_energy(u: torch.Tensor, spacing: float = 1.0) -> torch.Tensor:
    """Mean bending energy of a (B, C, D, H, W) field (units of u² / spacing⁴)."""
    c = u[:, :, 1:-1, 1:-1, 1:-1]

    def second(axis: int) -> torch.Tensor:
        lo = [slice(None), slice(None), slice(1, -1), slice(1, -1), slice(1, -1)]
        hi = list(lo)
        lo[axis], hi[axis] = slice(0, -2), slice(2, None)
        return u[tuple(hi)] - 2.0 * c + u[tuple(lo)]

    def mixed(a: int, b: int) -> torch.Tensor:
        def shift(sa: int, sb: int) -> torch.Tensor:
            idx = [slice(None), slice(None), slice(1, -1), slice(1, -1), slice(1, -1)]
            idx[a] = slice(1 + sa, u.shape[a] - 1 + sa)
            idx[b] = slice(1 + sb, u.shape[b] - 1 + sb)
            return u[tuple(idx)]

        return (shift(1, 1) - shift(1, -1) - shift(-1, 1) + shift(-1, -1)) / 4.0

    total = second(2) ** 2 + second(3) ** 2 + second(4) ** 2
    total = total + 2.0 * (mixed(2, 3) ** 2 + mixed(2, 4) ** 2 + mixed(3, 4) ** 2)
    return total.mean() / spacing**4


def _edges_and_neighbours(triangles: np.ndarray):
    """Unique edges (e, 2), pairs of triangles sharing an interior edge (p, 2)."""
    tri_edges = np.sort(np.concatenate([triangles[:, [0, 1]], triangles[:, [1, 2]], triangles[:, [2, 0]]]), axis=1)
    owner = np.tile(np.arange(len(triangles)), 3)
    edges, inverse, counts = np.unique(tri_edges, axis=0, return_inverse=True, return_counts=True)
    inverse = inverse.reshape(-1)
    order = np.argsort(inverse, kind="stable")
    first = np.searchsorted(inverse[order], np.flatnonzero(counts == 2))
    pairs = np.stack([owner[order][first], owner[order][first + 1]], axis=1)
    return edges, pairs


class SurfaceRegularizer:
    """Normal-consistency, Laplacian and edge terms for triangles over ``reference`` points."""

    def __init__(self, triangles: np.ndarray, reference: np.ndarray, dtype=torch.float32, device=None):
        triangles = np.asarray(triangles, dtype=np.int64)
        edges, pairs = _edges_and_neighbours(triangles)
        self.triangles = torch.as_tensor(triangles, device=device)
        self.edges = torch.as_tensor(edges, device=device)
        self.pairs = torch.as_tensor(pairs, device=device)
        vertices = np.unique(triangles)
        self.vertices = torch.as_tensor(vertices, device=device)
        # uniform Laplacian as a sparse matrix over the surface vertices (rows: vertices)
        both = np.concatenate([edges, edges[:, ::-1]])
        degree = np.bincount(both[:, 0], minlength=reference.shape[0]).astype(np.float64)
        rows, cols = both[:, 0], both[:, 1]
        vals = -1.0 / degree[rows]
        n = reference.shape[0]
        self.laplacian = torch.sparse_coo_tensor(
            np.stack([np.concatenate([vertices, rows]), np.concatenate([vertices, cols])]),
            np.concatenate([np.ones(len(vertices)), vals]),
            (n, n),
            dtype=dtype,
            device=device,
            check_invariants=True,
        ).coalesce()
        ref = torch.as_tensor(reference, dtype=dtype, device=device)
        self.ref_cos = self._pair_cosines(ref).detach()
        self.ref_laplacian_length = self._laplacian_length(ref).detach()
        self.ref_edge = self._edge_lengths(ref).detach()
        self.ref_edge = self.ref_edge / self.ref_edge.max()

    def _pair_cosines(self, x: torch.Tensor) -> torch.Tensor:
        p = x[self.triangles]
        n = torch.linalg.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
        n = n / n.norm(dim=-1, keepdim=True).clamp_min(1e-12)
        return (n[self.pairs[:, 0]] * n[self.pairs[:, 1]]).sum(-1)

    def _laplacian_length(self, x: torch.Tensor) -> torch.Tensor:
        lap = torch.sparse.mm(self.laplacian, x)[self.vertices]
        return (lap * lap).sum(-1).clamp_min(1e-20).sqrt()

    def _edge_lengths(self, x: torch.Tensor) -> torch.Tensor:
        return (x[self.edges[:, 0]] - x[self.edges[:, 1]]).norm(dim=-1)

    def normal_consistency(self, x: torch.Tensor) -> torch.Tensor:
        return ((self._pair_cosines(x) - self.ref_cos) ** 2).mean()

    def laplacian_loss(self, x: torch.Tensor) -> torch.Tensor:
        return ((self._laplacian_length(x) - self.ref_laplacian_length) ** 2).mean()

    def edge_loss(self, x: torch.Tensor) -> torch.Tensor:
        e = self._edge_lengths(x)
        return ((self.ref_edge - e / e.max()) ** 2).mean()
