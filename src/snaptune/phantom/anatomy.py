"""Random anatomy of one phantom case: template parameters, smooth deformation, rigid pose.

Chain of maps (all mm):

    template frame  y  --phi = exp(v)-->  phi(y)  --pose-->  world  x = R phi(y) + t

v is a smooth random stationary velocity field on a 160 mm control-point box around the
root (template frame, 2 mm voxels, control spacing 6 voxels, tapered to zero at the box
edge). Mesh nodes move forward by point-wise RK4 (:func:`integrate_points`); images are
rendered backwards through y = phi^-1(R^T (x - t)) with phi^-1 = exp(-v) by dense scaling
and squaring. The field's size stays inside the kernel's validated range
(max |v| <= 2 voxels = 4 mm, max |dv/dx| <= 0.3), where both routes agree to < 0.1 mm.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import torch
from scipy.ndimage import gaussian_filter

from ..config import ConfigError
from ..geometry.bspline import upsample
from ..geometry.diffeo import integrate_points, sample, scaling_and_squaring
from ..geometry.grid import ControlGrid, ImageGrid
from ..mesh.core import Mesh
from ..template import TemplateParams, build_template

DEFORM_VOXEL_MM = 2.0
DEFORM_SHAPE = (80, 80, 80)
DEFORM_CONTROL_SPACING = 6
#: largest |v| (mm) of the random deformation per difficulty
DEFORMATION_MM = {"easy": 2.0, "standard": 3.0, "hard": 4.0}


def _u(rng: np.random.Generator, lo: float, hi: float) -> float:
    return float(rng.uniform(lo, hi))


def sample_template_params(rng: np.random.Generator, difficulty: str, resolution: str) -> TemplateParams:
    """Adult aortic-root parameters; ``hard`` gives deep sinuses and billowing leaflets."""
    sinus = {"easy": (2.0, 3.5), "standard": (2.5, 4.5), "hard": (5.0, 7.5)}[difficulty]
    billow = {"easy": (2.0, 2.5), "standard": (2.0, 3.0), "hard": (3.0, 4.0)}[difficulty]
    for _ in range(200):
        annulus = _u(rng, 19.0, 29.0)
        commissure = annulus * _u(rng, 0.5, 0.66)
        values = dict(
            annulus_diameter=annulus,
            sinus_depth=_u(rng, *sinus),
            commissure_height=commissure,
            coaptation_height=commissure * _u(rng, 0.55, 0.75),
            sinus_height=commissure + _u(rng, *({"hard": (5.0, 9.0)}.get(difficulty, (3.0, 7.0)))),
            stj_ratio=_u(rng, 0.85, 1.1),
            ascending_ratio=_u(rng, 0.95, 1.25),
            ascending_length=_u(rng, 28.0, 40.0),
            root_base_height=_u(rng, 1.5, 4.0),
            wall_thickness=_u(rng, 1.5, 2.8),
            leaflet_thickness=_u(rng, 0.6, 1.3),
            leaflet_billow=_u(rng, *billow),
            lv_diameter=_u(rng, 32.0, 46.0),
            lv_length=_u(rng, 22.0, 32.0),
            lv_wall_thickness=_u(rng, 8.0, 12.0),
            lv_tilt=_u(rng, 5.0, 25.0),
            resolution=resolution,
        )
        try:
            return TemplateParams.create(**values)
        except ConfigError:
            continue
    raise RuntimeError("could not draw valid template parameters in 200 tries")  # pragma: no cover


def rotation_matrix(angles_deg: np.ndarray) -> np.ndarray:
    """R = Rz(c) Ry(b) Rx(a) for angles (a, b, c) in degrees."""
    a, b, c = np.deg2rad(angles_deg)
    rx = np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])
    ry = np.array([[np.cos(b), 0, np.sin(b)], [0, 1, 0], [-np.sin(b), 0, np.cos(b)]])
    rz = np.array([[np.cos(c), -np.sin(c), 0], [np.sin(c), np.cos(c), 0], [0, 0, 1]])
    return rz @ ry @ rx


@dataclass
class Deformation:
    """Smooth diffeomorphism of the template frame (see the module docstring)."""

    grid: ImageGrid
    ctrl: torch.Tensor  # (1, 3, c, c, c) velocity control values, voxels
    inverse: torch.Tensor = field(init=False)  # dense displacement of exp(-v), voxels

    def __post_init__(self) -> None:
        v = upsample(-self.ctrl, DEFORM_CONTROL_SPACING, self.grid.shape)
        self.inverse = scaling_and_squaring(v, steps=7)

    @classmethod
    def random(cls, rng: np.random.Generator, centre: np.ndarray, max_mm: float) -> "Deformation":
        grid = ImageGrid.centred(centre, DEFORM_SHAPE, (DEFORM_VOXEL_MM,) * 3)
        cg = ControlGrid(DEFORM_SHAPE, DEFORM_CONTROL_SPACING)
        raw = np.stack([gaussian_filter(rng.normal(size=cg.shape), 1.0) for _ in range(3)])
        taper = np.ones(cg.shape[0])
        taper[:3], taper[-3:] = [0.0, 0.3, 0.7], [0.7, 0.3, 0.0]
        raw *= taper[:, None, None] * taper[None, :, None] * taper[None, None, :]
        ctrl = torch.as_tensor(raw[None], dtype=torch.float64)
        v = upsample(ctrl, DEFORM_CONTROL_SPACING, DEFORM_SHAPE)
        grad = torch.stack(torch.gradient(v[0], dim=(1, 2, 3))).abs().max()
        scale = min(max_mm / DEFORM_VOXEL_MM / float(v.abs().max()), 0.3 / float(grad))
        return cls(grid, (ctrl * scale).float())

    def forward(self, points_mm: np.ndarray) -> np.ndarray:
        vox = self.grid.world_to_voxel(torch.as_tensor(points_mm, dtype=torch.float64)).float()
        out = integrate_points(self.ctrl, DEFORM_CONTROL_SPACING, vox, steps=4)
        return self.grid.voxel_to_world(out.double()).numpy()

    def backward(self, points_mm: torch.Tensor) -> torch.Tensor:
        """phi^-1 of (N, 3) float32 template-frame points (mm)."""
        vox = self.grid.world_to_voxel(points_mm)
        disp = sample(self.inverse, vox[None])[0]
        return points_mm + disp * DEFORM_VOXEL_MM

    def max_displacement_mm(self) -> float:
        return float(self.inverse.norm(dim=1).max()) * DEFORM_VOXEL_MM


@dataclass
class Anatomy:
    """Everything drawn for one case, and the ground-truth mesh in world mm."""

    params: TemplateParams
    template: Mesh
    deformation: Deformation
    rotation: np.ndarray  # (3, 3)
    translation: np.ndarray  # (3,) world position of the template origin
    rotation_deg: np.ndarray

    def world_mesh(self) -> Mesh:
        moved = self.deformation.forward(self.template.points)
        return self.template.copy(points=moved @ self.rotation.T + self.translation)

    def to_template(self, world: torch.Tensor) -> torch.Tensor:
        """Template-frame coordinates of world points: phi^-1(R^T (x - t))."""
        r = torch.as_tensor(self.rotation, dtype=world.dtype)
        posed = (world - torch.as_tensor(self.translation, dtype=world.dtype)) @ r
        return self.deformation.backward(posed)


def sample_anatomy(rng: np.random.Generator, difficulty: str, resolution: str, root_centre: np.ndarray, max_rotation: float) -> Anatomy:
    """Draw parameters, deformation and pose; ``root_centre`` is where the sinus centre lands."""
    params = sample_template_params(rng, difficulty, resolution)
    template = build_template(params)
    centre = np.array([0.0, 0.0, params.sinus_height / 2.0])
    deformation = Deformation.random(rng, centre, DEFORMATION_MM[difficulty])
    angles = rng.uniform(-max_rotation, max_rotation, 3)
    rot = rotation_matrix(angles)
    translation = np.asarray(root_centre) - rot @ centre
    return Anatomy(params, template, deformation, rot, translation, angles)
