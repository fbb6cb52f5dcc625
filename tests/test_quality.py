"""Quality metrics: analytic values and a cross-check against VTK's Verdict (pyvista)."""

import numpy as np
import pytest
import pyvista as pv
import torch

from snaptune.geometry import hex_scaled_jacobian, hex_skew, tet_min_dihedral_angle, tet_scaled_jacobian

from conftest import UNIT_CUBE

REGULAR_TET = np.array([[1, 1, 1], [-1, 1, -1], [1, -1, -1], [-1, -1, 1]], dtype=np.float64)  # positive orientation


def _random_hexes(rng, n=300):
    """Valid (small noise), distorted (large noise) and inverted (mirrored top) hexes."""
    valid = UNIT_CUBE + rng.normal(0, 0.08, (n, 8, 3))
    distorted = UNIT_CUBE + rng.normal(0, 0.3, (n, 8, 3))
    inverted = UNIT_CUBE + rng.normal(0, 0.05, (n, 8, 3))
    inverted[:, 4:, 2] *= -1.0
    folded = UNIT_CUBE + rng.normal(0, 0.05, (n, 8, 3))
    folded[:, 6] = [0.2, 0.2, 0.1]  # one corner pushed through the cell
    return np.concatenate([valid, distorted, inverted, folded]) * rng.uniform(0.5, 5.0, (4 * n, 1, 1))


def _vtk_quality(corners: np.ndarray, cell_type, measure: str) -> np.ndarray:
    n, k, _ = corners.shape
    cells = np.hstack([np.full((n, 1), k), np.arange(n * k).reshape(n, k)]).ravel()
    grid = pv.UnstructuredGrid(cells, np.full(n, cell_type), corners.reshape(-1, 3))
    return np.asarray(grid.cell_quality(measure).cell_data[measure])


def test_unit_cube_is_perfect():
    cube = torch.tensor(UNIT_CUBE)[None]
    assert hex_scaled_jacobian(cube).item() == pytest.approx(1.0, abs=1e-12)
    assert hex_skew(cube).item() == pytest.approx(0.0, abs=1e-12)
    # a box of any aspect ratio and a rotated, scaled, shifted cube are perfect too
    box = cube * torch.tensor([3.0, 0.2, 7.0])
    rot = torch.tensor(np.linalg.qr(np.random.default_rng(0).normal(size=(3, 3)))[0])
    rot = rot * torch.sign(torch.linalg.det(rot))
    moved = (cube @ rot.T) * 4.2 + 11.0
    assert hex_scaled_jacobian(torch.cat([box, moved])).numpy() == pytest.approx([1.0, 1.0], abs=1e-12)
    assert hex_skew(torch.cat([box, moved])).numpy() == pytest.approx([0.0, 0.0], abs=1e-12)


def test_hex_metrics_match_vtk():
    corners = _random_hexes(np.random.default_rng(42))
    t = torch.tensor(corners)
    sj_vtk = _vtk_quality(corners, pv.CellType.HEXAHEDRON, "scaled_jacobian")
    skew_vtk = _vtk_quality(corners, pv.CellType.HEXAHEDRON, "skew")
    assert (sj_vtk <= 0).sum() > 300  # the sample really contains inverted cells
    np.testing.assert_allclose(hex_scaled_jacobian(t).numpy(), sj_vtk, atol=1e-6)
    np.testing.assert_allclose(hex_skew(t).numpy(), skew_vtk, atol=1e-6)


def test_tet_scaled_jacobian_matches_vtk():
    rng = np.random.default_rng(7)
    corners = REGULAR_TET + rng.normal(0, 0.6, (1000, 4, 3))
    corners[::3] = corners[::3][:, [1, 0, 2, 3]]  # a third of them inverted
    sj_vtk = _vtk_quality(corners, pv.CellType.TETRA, "scaled_jacobian")
    assert (sj_vtk < 0).sum() > 50 and (sj_vtk > 0.5).sum() > 50
    np.testing.assert_allclose(tet_scaled_jacobian(torch.tensor(corners)).numpy(), sj_vtk, atol=1e-6)
    assert tet_scaled_jacobian(torch.tensor(REGULAR_TET)[None]).item() == pytest.approx(1.0, abs=1e-12)


def _dihedral_from_outward_normals(tet: np.ndarray) -> float:
    """Independent reference: pi minus the angle between outward normals of face pairs."""
    faces = [[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]]
    sign = np.sign(np.linalg.det(np.stack([tet[1] - tet[0], tet[2] - tet[0], tet[3] - tet[0]])))
    normals = []
    for f in faces:
        a, b, c = tet[f]
        n = np.cross(b - a, c - a) * sign
        normals.append(n / np.linalg.norm(n))
    return min(180.0 - np.degrees(np.arccos(np.clip(normals[i] @ normals[j], -1, 1))) for i in range(4) for j in range(i + 1, 4))


def test_tet_min_dihedral_angle():
    rng = np.random.default_rng(3)
    corners = REGULAR_TET + rng.normal(0, 0.5, (400, 4, 3))
    ours = tet_min_dihedral_angle(torch.tensor(corners)).numpy()
    ref = np.array([_dihedral_from_outward_normals(c) for c in corners])
    np.testing.assert_allclose(ours, ref, atol=1e-6)
    assert tet_min_dihedral_angle(torch.tensor(REGULAR_TET)[None]).item() == pytest.approx(np.degrees(np.arccos(1 / 3)), abs=1e-9)
    # inverted tetrahedra have the same dihedral angles as their mirror image
    assert tet_min_dihedral_angle(torch.tensor(corners[:, [1, 0, 2, 3]])).numpy() == pytest.approx(ours, abs=1e-9)
    # VTK's tetra "min_angle" is not compared: Verdict computes it from face normals of
    # mixed orientation, so it is not the minimum dihedral angle (see docs/quality.md)


def test_metrics_are_differentiable():
    corners = torch.tensor(UNIT_CUBE[None] + np.random.default_rng(1).normal(0, 0.1, (5, 8, 3)), requires_grad=True)
    (hex_scaled_jacobian(corners).sum() + hex_skew(corners).sum()).backward()
    assert torch.isfinite(corners.grad).all() and corners.grad.abs().sum() > 0
