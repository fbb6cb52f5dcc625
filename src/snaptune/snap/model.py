r"""The snap model h_theta: image crop -> control values -> deformed template (world mm).

The template M0 is placed in the crop with its sinus centre (0, 0, H/2) at the crop centre
and its axes along the crop's axes. The network's control values v (crop voxels of the
128³ reference crop) are integrated point-wise, phi = exp(v); with ``cfg.affine`` a global affine map
from the bottleneck follows, T(x) = A (x - c) + c + t about the crop centre c (A = I + 0.1 P,
t = 2 p_t voxels, P and p_t the head's outputs; identity at initialisation). The vertices are
mapped back to world mm: V = crop.voxel_to_world(T(phi(crop.world_to_voxel(V0_world)))).
The affine head carries the global part of the fit (position, size, tilt of the root), which
a convolutional field learns slowly; the loss is unchanged, as it only sees the final vertices.

Loss (method.md §5, §6): multi-class squared chamfer between the predicted base surfaces and
the labels (mm²), plus lambda_0 Psi (vol), bending energy of v (smooth), or the surface terms
(surface), summed over the deep-supervision heads with weights 1, 1/2, 1/4, ... (normalised).
"""

from __future__ import annotations

import numpy as np
import torch

from ..geometry.affine import affine_from_params, apply_affine
from ..geometry.diffeo import integrate_points
from ..geometry.distance import chamfer
from ..geometry.grid import ControlGrid, ImageGrid
from ..geometry.regularizers import SurfaceRegularizer, bending_energy
from ..geometry.strain import StrainEnergy
from ..mesh.core import Mesh
from ..mesh.topology import triangulate
from ..template import TemplateParams, build_template
from .config import TrainConfig
from .network import SnapUNet

REFERENCE_SIZE = 128  # control grid defined on the 128³ crop
AFFINE_LINEAR_SCALE = 0.1  # one unit of the affine head: 10 % of stretch / shear / rotation
AFFINE_TRANSLATION_SCALE = 2.0  # one unit of the affine head: 2 reference voxels (2.5 mm for 160 mm)


class SnapModel(torch.nn.Module):
    def __init__(self, cfg: TrainConfig, device: str | torch.device = "cpu"):
        super().__init__()
        self.cfg = cfg
        self.params = TemplateParams(resolution=cfg.template_resolution)
        self.template: Mesh = build_template(self.params)
        self.net = SnapUNet(cfg.base_width, cfg.levels, cfg.dropout, cfg.deep_supervision, affine=cfg.affine)
        self.control = ControlGrid((REFERENCE_SIZE,) * 3, cfg.control_spacing)
        self.template_centre = np.array([0.0, 0.0, self.params.sinus_height / 2.0])
        self.classes = [c.name for c in self.template.components]
        self.to_device(device)

    def to_device(self, device: str | torch.device) -> "SnapModel":
        """Move the network and every loss constant (node lists, strain, surface terms) to ``device``."""
        self.device = torch.device(device)
        self.net.to(self.device)
        self.base_nodes = [torch.as_tensor(np.unique(c.base_faces), device=self.device) for c in self.template.components]
        self.strain = StrainEnergy(self.template, self.cfg.lambda_thickness, device=self.device)
        tris = np.concatenate([triangulate(c.base_faces) for c in self.template.components])
        self.surface = SurfaceRegularizer(tris, self.template.points, device=self.device)
        return self

    def reference_crop(self, centre_mm, rotation=None) -> ImageGrid:
        spacing = self.cfg.crop_mm / REFERENCE_SIZE
        return ImageGrid.centred(centre_mm, (REFERENCE_SIZE,) * 3, (spacing,) * 3, rotation)

    def initial_vertices(self, crop: ImageGrid) -> torch.Tensor:
        """Template vertices placed in the crop, in reference-crop voxels (N, 3)."""
        m = np.asarray(crop.direction)
        centre = crop.voxel_to_world(torch.tensor([(REFERENCE_SIZE - 1) / 2.0] * 3, dtype=torch.float64)).numpy()
        world = (self.template.points - self.template_centre) @ m.T + centre
        return crop.world_to_voxel(torch.as_tensor(world)).float().to(self.device)

    def forward(self, image: torch.Tensor, crop: ImageGrid, net: torch.nn.Module | None = None) -> tuple[list[torch.Tensor], list[torch.Tensor]]:
        """(vertices (world mm) of every head, their control values) for a (1, 1, n, n, n) normalised crop.

        ``net``: the network to run instead of ``self.net`` (its DDP wrapper when training on several processes).
        """
        ctrl, params = (net or self.net)(image, self.control.shape, self.control.spacing, REFERENCE_SIZE)
        v0 = self.initial_vertices(crop)
        if params is not None:  # one global map, shared by every head
            matrix, shift = affine_from_params(params[0], AFFINE_LINEAR_SCALE, AFFINE_TRANSLATION_SCALE)
            centre = torch.full((3,), (REFERENCE_SIZE - 1) / 2.0, device=v0.device)
        out = []
        for c in ctrl:
            vox = integrate_points(c, self.control.spacing, v0)
            if params is not None:
                vox = apply_affine(vox, matrix, shift, centre)
            out.append(crop.voxel_to_world(vox.double()).float())
        return out, ctrl

    def loss(self, vertices: list[torch.Tensor], ctrl: list[torch.Tensor], labels: dict[str, torch.Tensor]) -> tuple[torch.Tensor, dict[str, float]]:
        """Weighted loss over heads (vertices and control values from :meth:`forward`, labels in world mm).

        Returns (loss, {"chamfer": mm², "reg": ...}) with the parts of the finest head."""
        cfg = self.cfg
        weights = np.array([0.5**k for k in range(len(vertices))])
        weights = weights / weights.sum()
        total, parts = 0.0, {}
        for k, (v, w) in enumerate(zip(vertices, weights)):
            cd = torch.stack([chamfer(v[nodes], labels[name].float().to(v.device)) for name, nodes in zip(self.classes, self.base_nodes) if name in labels]).mean()
            if cfg.mode == "vol":
                reg = cfg.lambda_strain * self.strain(v)
            elif cfg.mode == "smooth":
                reg = cfg.lambda_bending * bending_energy(ctrl[k])
            else:
                reg = cfg.lambda_normal * self.surface.normal_consistency(v) + cfg.lambda_laplacian * self.surface.laplacian_loss(v) + cfg.lambda_edge * self.surface.edge_loss(v)
            total = total + w * (cd + reg)
            if k == 0:
                parts = {"chamfer": float(cd.detach()), "reg": float(reg.detach())}
        return total, parts
