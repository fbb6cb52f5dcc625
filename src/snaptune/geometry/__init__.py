"""Geometry kernel: pure, vectorised, differentiable functions (torch tensors in and out)."""

from .quality import hex_scaled_jacobian, hex_skew, tet_min_dihedral_angle, tet_scaled_jacobian

__all__ = ["hex_scaled_jacobian", "hex_skew", "tet_min_dihedral_angle", "tet_scaled_jacobian"]
