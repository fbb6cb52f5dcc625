r"""Chamfer and Hausdorff distances between point sets (mm), nearest neighbours by KD-tree.

For point sets A (n, 3) and B (m, 3) and the one-sided term

    L(A, B) = mean_{a in A} min_{b in B} d(a, b)^p       p = 2 (losses) or 1 (metrics)

* :func:`chamfer` — symmetric (L(A, B) + L(B, A)) / 2, or one-sided L(A, B);
* :func:`multiclass_chamfer` — 1/(2N) sum_i [L(X_i, Y_i) + L(Y_i, X_i)] over N classes;
* :func:`hausdorff` — max(max_a min_b d, max_b min_a d).

Nearest neighbours are found by a KD-tree (``pykdtree``, OpenMP queries) on detached copies — no
gradient flows through the *choice* of neighbour, exactly as with brute force, whose argmin
is piecewise constant — and the distances are then computed by gathering the chosen
points, so gradients reach both point sets. Values and gradients equal brute-force
``torch.cdist`` (tested), at a fraction of its O(n·m) cost and memory.
"""

from __future__ import annotations

import numpy as np
import torch
from pykdtree.kdtree import KDTree


def nearest(query: torch.Tensor, points: torch.Tensor) -> torch.Tensor:
    """Index into ``points`` of each query's nearest neighbour ((n,) int64, no gradient)."""
    dtype = np.float64 if query.dtype == torch.float64 else np.float32
    pts = np.ascontiguousarray(points.detach().cpu().numpy(), dtype=dtype)
    qry = np.ascontiguousarray(query.detach().cpu().numpy(), dtype=dtype)
    _, idx = KDTree(pts, leafsize=16).query(qry, k=1)
    return torch.as_tensor(idx.astype(np.int64), device=query.device)


def directed_distances(a: torch.Tensor, b: torch.Tensor, squared: bool = True) -> torch.Tensor:
    """min_b |a - b| (or its square) for every a: (n,), differentiable in a and b."""
    diff = a - b[nearest(a, b)]
    d2 = (diff * diff).sum(-1)
    if squared:
        return d2
    # sqrt with a safe gradient where a point coincides with its neighbour
    return torch.where(d2 > 0, d2.clamp_min(1e-30).sqrt(), torch.zeros_like(d2))


def chamfer(a: torch.Tensor, b: torch.Tensor, squared: bool = True, symmetric: bool = True) -> torch.Tensor:
    """Chamfer distance between (n, 3) and (m, 3) point sets (scalar)."""
    ab = directed_distances(a, b, squared).mean()
    if not symmetric:
        return ab
    return 0.5 * (ab + directed_distances(b, a, squared).mean())


def multiclass_chamfer(xs, ys, squared: bool = True, symmetric: bool = True) -> torch.Tensor:
    """Mean over classes of :func:`chamfer` (``xs``, ``ys`` sequences of point sets)."""
    if len(xs) != len(ys) or not xs:
        raise ValueError(f"need the same non-zero number of classes, got {len(xs)} and {len(ys)}")
    return torch.stack([chamfer(x, y, squared, symmetric) for x, y in zip(xs, ys)]).mean()


def hausdorff(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """Symmetric Hausdorff distance (same units as the points)."""
    return torch.maximum(directed_distances(a, b, False).max(), directed_distances(b, a, False).max())
