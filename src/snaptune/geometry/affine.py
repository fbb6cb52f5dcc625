r"""Global affine maps of point sets about a centre (any units; batched or not).

x' = A (x - c) + c + t, with A = I + s_A * P (P the 3x3 part of the parameters) and
t = s_t * p_t: a zero parameter vector is the identity, and the scales s_A, s_t set how far one
unit of a (network) output moves the map, so that a zero-initialised head starts at the identity
and learns in well-conditioned steps. The map keeps orientation (no element inverts) while
det A > 0, which holds whenever the spectral norm of s_A P is below 1 (then I + u s_A P is never
singular for u in [0, 1]).
"""

from __future__ import annotations

import torch


def affine_from_params(params: torch.Tensor, linear_scale: float, translation_scale: float) -> tuple[torch.Tensor, torch.Tensor]:
    """(A (..., 3, 3), t (..., 3)) from (..., 12) parameters: A = I + linear_scale * P, t = translation_scale * p_t."""
    if params.shape[-1] != 12:
        raise ValueError(f"affine parameters need 12 values in the last axis, got shape {tuple(params.shape)}")
    eye = torch.eye(3, dtype=params.dtype, device=params.device)
    matrix = eye + linear_scale * params[..., :9].reshape(*params.shape[:-1], 3, 3)
    return matrix, translation_scale * params[..., 9:]


def apply_affine(points: torch.Tensor, matrix: torch.Tensor, translation: torch.Tensor, centre: torch.Tensor) -> torch.Tensor:
    """A (x - c) + c + t for (N, 3) points (or (B, N, 3) with (B, 3, 3) / (B, 3) maps)."""
    centre = torch.as_tensor(centre, dtype=points.dtype, device=points.device)
    offset = (centre + translation).unsqueeze(-2)
    return (points - centre) @ matrix.transpose(-1, -2) + offset
