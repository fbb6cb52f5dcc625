"""Geometry kernel: pure, vectorised, differentiable functions (torch tensors in and out).

affine      global affine maps about a centre (identity at zero parameters)
grid        crop grids (world mm <-> crop voxels) and B-spline control grids
bspline     cubic B-spline upsampling (separable) and evaluation at points
diffeo      diffeomorphic integration: scaling and squaring, point-wise RK4
distance    chamfer / Hausdorff with KD-tree neighbours and gather gradients
strain      anisotropic ARAP strain energy Psi
regularizers bending energy, surface normal / Laplacian / edge terms
quality     Verdict element quality (scaled Jacobian, skew, dihedral angles)
"""

from .affine import affine_from_params, apply_affine
from .bspline import evaluate, upsample
from .diffeo import compose, integrate_points, jacobian_determinant, sample, scaling_and_squaring
from .distance import chamfer, hausdorff, multiclass_chamfer, nearest
from .grid import ControlGrid, ImageGrid
from .quality import hex_scaled_jacobian, hex_skew, tet_min_dihedral_angle, tet_scaled_jacobian
from .regularizers import SurfaceRegularizer, bending_energy
from .strain import StrainEnergy

__all__ = [
    "ControlGrid",
    "ImageGrid",
    "StrainEnergy",
    "SurfaceRegularizer",
    "affine_from_params",
    "apply_affine",
    "bending_energy",
    "chamfer",
    "compose",
    "evaluate",
    "hausdorff",
    "hex_scaled_jacobian",
    "hex_skew",
    "integrate_points",
    "jacobian_determinant",
    "multiclass_chamfer",
    "nearest",
    "sample",
    "scaling_and_squaring",
    "tet_min_dihedral_angle",
    "tet_scaled_jacobian",
    "upsample",
]
