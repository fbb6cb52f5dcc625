"""Strain energy, bending energy and surface regularisers: analytic cases."""

import numpy as np
import pytest
import torch

from snaptune.evaluate.accuracy import thickness_error
from snaptune.geometry.regularizers import SurfaceRegularizer, bending_energy
from snaptune.geometry.strain import StrainEnergy, arap_and_stretch
from snaptune.mesh import triangulate


def random_rotation(seed: int) -> torch.Tensor:
    q = torch.linalg.qr(torch.randn(3, 3, generator=torch.Generator().manual_seed(seed), dtype=torch.float64))[0]
    return q * torch.sign(torch.linalg.det(q))


def test_rigid_motion_has_zero_strain_energy(template):
    energy = StrainEnergy(template, lambda_1=10.0, dtype=torch.float64)
    pts = torch.as_tensor(template.points)
    assert energy(pts).item() < 1e-10
    for seed in range(3):
        moved = pts @ random_rotation(seed).T + torch.tensor([5.0, -3.0, 12.0], dtype=torch.float64)
        assert energy(moved).item() < 1e-10


def test_uniaxial_stretch_along_thickness_direction():
    d = torch.tensor([[0.0, 0.6, 0.8]], dtype=torch.float64)
    for s in (0.7, 1.0, 1.3, 2.0):
        F = (torch.eye(3, dtype=torch.float64) + (s - 1.0) * d.T @ d)[None]
        arap, stretch = arap_and_stretch(F, d)
        assert arap.item() == pytest.approx((s - 1.0) ** 2, abs=1e-12)
        assert stretch.item() == pytest.approx((s - 1.0) ** 2, abs=1e-12)
    # stretch across the thickness direction leaves the anisotropic term at zero
    F = (torch.eye(3, dtype=torch.float64) + 0.5 * torch.tensor([[1.0, 0, 0]]).T @ torch.tensor([[1.0, 0, 0]]))[None]
    _, stretch = arap_and_stretch(F, d)
    assert stretch.item() == pytest.approx(0.0, abs=1e-12)


def test_uniform_scaling_of_the_template(template):
    """F = s I in every cell: Psi = 3 (s-1)^2 + lambda_1 (s-1)^2 exactly."""
    lam = 10.0
    energy = StrainEnergy(template, lambda_1=lam, dtype=torch.float64)
    s = 1.1
    value = energy(torch.as_tensor(template.points) * s).item()
    assert value == pytest.approx((3 + lam) * (s - 1) ** 2, rel=1e-9)


def test_gradients_finite_at_rest_and_inversion_penalised(template):
    energy = StrainEnergy(template, dtype=torch.float64)
    pts = torch.as_tensor(template.points).clone().requires_grad_(True)
    energy(pts).backward()
    assert torch.isfinite(pts.grad).all() and pts.grad.abs().max() < 1e-8
    F = torch.diag(torch.tensor([1.0, 1.0, -1.0], dtype=torch.float64))[None]  # a reflection
    arap, _ = arap_and_stretch(F, torch.tensor([[1.0, 0, 0]], dtype=torch.float64))
    assert arap.item() == pytest.approx(4.0)  # distance to the nearest rotation


def test_bending_energy_zero_for_affine_and_positive_otherwise():
    z, y, x = torch.meshgrid(*[torch.arange(12, dtype=torch.float64)] * 3, indexing="ij")
    grid = torch.stack([x, y, z])
    A = torch.tensor([[0.1, 0.3, -0.2], [0.05, -0.1, 0.2], [0.3, 0.0, 0.1]], dtype=torch.float64)
    affine = (torch.einsum("ij,jzyx->izyx", A, grid) + torch.tensor([1.0, 2.0, 3.0])[:, None, None, None])[None]
    assert bending_energy(affine).item() < 1e-20
    quad = affine.clone()
    quad[:, 0] += 0.01 * x**2  # u_xx = 0.02
    assert bending_energy(quad).item() == pytest.approx(0.02**2 / 3, rel=1e-9)  # one of 3 components


def test_surface_terms_zero_on_template_and_rigid_invariant(template):
    tris = triangulate(template.components[0].base_faces)
    pts = torch.as_tensor(template.points)
    reg = SurfaceRegularizer(tris, template.points, dtype=torch.float64)
    moved = pts @ random_rotation(4).T + 7.0
    for term in (reg.normal_consistency, reg.laplacian_loss, reg.edge_loss):
        assert term(pts).item() < 1e-12
        assert term(moved).item() < 1e-12
    bumped = pts.clone()
    bumped[tris[:50, 0]] += 0.5
    for term in (reg.normal_consistency, reg.laplacian_loss, reg.edge_loss):
        assert term(bumped).item() > 1e-6


def test_thickness_error(template):
    assert thickness_error(template.points, template)["mean"] == pytest.approx(0.0, abs=1e-12)
    scaled = template.points * 1.1  # every thickness grows by 10 %
    err = thickness_error(scaled, template)
    assert set(err) == {"aorta", "leaflet_1", "leaflet_2", "leaflet_3", "mean"}
    assert err["aorta"] == pytest.approx(0.1 * 2.0, rel=0.05)
    assert err["leaflet_1"] == pytest.approx(0.1 * 1.0, rel=0.05)


def test_strain_gradient_matches_finite_differences():
    g = torch.Generator().manual_seed(3)
    F = (torch.eye(3, dtype=torch.float64) + 0.3 * torch.randn(6, 3, 3, generator=g, dtype=torch.float64)).requires_grad_(True)
    d = torch.nn.functional.normalize(torch.randn(6, 3, generator=g, dtype=torch.float64), dim=-1)
    assert torch.autograd.gradcheck(lambda f: sum(t.sum() for t in arap_and_stretch(f, d)), (F,))
