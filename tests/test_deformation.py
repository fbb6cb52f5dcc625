"""B-spline deformation: grids, evaluation routes, diffeomorphic integration."""

import numpy as np
import pytest
import torch
from scipy.ndimage import gaussian_filter

from snaptune.geometry.affine import affine_from_params, apply_affine
from snaptune.geometry.bspline import bspline_weights, evaluate, upsample
from snaptune.geometry.diffeo import compose, identity_grid, integrate_points, jacobian_determinant, sample, scaling_and_squaring
from snaptune.geometry.grid import ControlGrid, ImageGrid

SHAPE = (40, 36, 32)  # D, H, W
GRID = ControlGrid(SHAPE, 3)


def smooth_field(seed: int, max_v: float = 2.0, max_grad: float = 0.35) -> torch.Tensor:
    """Control values of a random velocity field at the edge of the documented range:
    scaled until max |v| = max_v voxels or max |dv_i/dx_j| = max_grad, whichever comes first."""
    rng = np.random.default_rng(seed)
    ctrl = torch.tensor(np.stack([gaussian_filter(x, 1.5) for x in rng.normal(size=(3, *GRID.shape))])[None])
    v = upsample(ctrl, 3, SHAPE)
    grad = torch.stack(torch.gradient(v[0], dim=(1, 2, 3))).abs().max()
    return ctrl * min(max_v / v.abs().max(), max_grad / grad)


def test_crop_grid_round_trip_and_centre():
    direction = np.linalg.qr(np.random.default_rng(0).normal(size=(3, 3)))[0]
    grid = ImageGrid.centred([10.0, -20.0, 35.0], (16, 20, 24), (1.25, 0.8, 2.0), direction)
    p = torch.randn(50, 3, dtype=torch.float64) * 30
    assert torch.allclose(grid.voxel_to_world(grid.world_to_voxel(p)), p, atol=1e-10)
    centre_voxel = torch.tensor([(24 - 1) / 2, (20 - 1) / 2, (16 - 1) / 2], dtype=torch.float64)
    assert torch.allclose(grid.voxel_to_world(centre_voxel), torch.tensor([10.0, -20.0, 35.0], dtype=torch.float64))
    # voxel steps are the spacing along each direction column
    step = grid.voxel_to_world(torch.tensor([1.0, 0, 0], dtype=torch.float64)) - grid.voxel_to_world(torch.zeros(3, dtype=torch.float64))
    assert torch.allclose(step, torch.as_tensor(direction[:, 0] * 1.25))


def test_control_grid_covers_the_image_with_a_ring_outside():
    g = ControlGrid((128, 128, 128), 3)
    assert g.shape == (46, 46, 46)
    pos = g.positions()
    assert pos[0, 0, 0].tolist() == [-3.0, -3.0, -3.0]
    assert pos[-1, -1, -1, 0] >= 127 + 3  # support of the last voxel is inside the grid


def test_bspline_weights_partition_of_unity_and_linear_precision():
    t = torch.rand(100, dtype=torch.float64)
    w = bspline_weights(t)
    assert torch.allclose(w.sum(-1), torch.ones(100, dtype=torch.float64))
    # control values on a line reproduce the line exactly: sum w_k (k - 1 + t_0) = t
    assert torch.allclose((w * (torch.arange(4) - 1.0)).sum(-1), t)


def test_dense_and_pointwise_evaluation_agree():
    ctrl = torch.randn(2, 3, *GRID.shape, dtype=torch.float64)
    dense = upsample(ctrl, 3, SHAPE)
    pts = identity_grid(SHAPE, torch.float64).reshape(-1, 3)[::13]
    at_points = evaluate(ctrl, 3, pts)  # (B, N, 3)
    on_grid = dense.permute(0, 2, 3, 4, 1).reshape(2, -1, 3)[:, ::13]
    assert torch.allclose(at_points, on_grid, atol=1e-12)


def test_zero_field_is_identity_and_constant_field_translates():
    pts = torch.rand(200, 3, dtype=torch.float64) * torch.tensor([31.0, 35.0, 39.0])
    zero = GRID.zeros(dtype=torch.float64)
    assert torch.equal(integrate_points(zero, 3, pts), pts)
    assert torch.equal(scaling_and_squaring(upsample(zero, 3, SHAPE)), torch.zeros(1, 3, *SHAPE, dtype=torch.float64))
    shift = torch.tensor([1.5, -0.75, 2.25], dtype=torch.float64)
    const = zero + shift[None, :, None, None, None]
    assert torch.allclose(integrate_points(const, 3, pts), pts + shift, atol=1e-12)
    u = scaling_and_squaring(upsample(const, 3, SHAPE))
    inner = u[:, :, 4:-4, 4:-4, 4:-4]
    assert torch.allclose(inner, shift[None, :, None, None, None].expand_as(inner), atol=1e-12)


def test_exp_v_composed_with_exp_minus_v_is_identity():
    ctrl = smooth_field(1, 2.0)
    v = upsample(ctrl, 3, SHAPE)
    grad = torch.stack(torch.gradient(v[0], dim=(1, 2, 3))).abs().max()
    assert grad <= 0.35 + 1e-9 and v.abs().max() <= 2.0 + 1e-9  # inside the documented range
    residual = compose(scaling_and_squaring(v), scaling_and_squaring(-v))[:, :, 6:-6, 6:-6, 6:-6]
    assert residual.norm(dim=1).max() < 0.05
    pts = torch.rand(300, 3, dtype=torch.float64) * 20 + 6
    back = integrate_points(-ctrl, 3, integrate_points(ctrl, 3, pts))
    assert (back - pts).norm(dim=1).max() < 0.05


def test_jacobian_positive_and_routes_agree():
    for seed in (2, 3):
        ctrl = smooth_field(seed, 2.0)
        u = scaling_and_squaring(upsample(ctrl, 3, SHAPE))
        assert jacobian_determinant(u).min() > 0
        pts = torch.rand(500, 3, dtype=torch.float64) * 20 + 6
        dense = pts + sample(u, pts[None])[0]
        assert (integrate_points(ctrl, 3, pts) - dense).norm(dim=1).max() < 0.05


def test_gradcheck_float64():
    small = ControlGrid((10, 9, 8), 3)
    ctrl = (torch.randn(1, 3, *small.shape, dtype=torch.float64) * 0.3).requires_grad_(True)
    pts = (torch.rand(6, 3, dtype=torch.float64) * 6 + 1).requires_grad_(True)
    assert torch.autograd.gradcheck(lambda c, p: integrate_points(c, 3, p, steps=2), (ctrl, pts))
    assert torch.autograd.gradcheck(lambda c: scaling_and_squaring(upsample(c, 3, (10, 9, 8)), steps=3), (ctrl,))


def test_affine_map_identity_rotation_about_the_centre_and_batches():
    pts = torch.randn(100, 3, dtype=torch.float64) * 20
    centre = torch.tensor([3.0, -4.0, 10.0], dtype=torch.float64)
    matrix, shift = affine_from_params(torch.zeros(12, dtype=torch.float64), 0.1, 2.0)
    assert torch.allclose(apply_affine(pts, matrix, shift, centre), pts, rtol=0, atol=1e-12)
    # a rotation about c plus t: distances to c kept, c goes to c + t, same as numpy
    rot = torch.as_tensor(np.linalg.qr(np.random.default_rng(1).normal(size=(3, 3)))[0])
    rot = rot * torch.sign(torch.linalg.det(rot))
    params = torch.cat([(rot - torch.eye(3, dtype=torch.float64)).flatten() / 0.1, torch.tensor([1.0, 2.0, -3.0], dtype=torch.float64)])
    matrix, shift = affine_from_params(params, 0.1, 2.0)
    assert torch.allclose(shift, torch.tensor([2.0, 4.0, -6.0], dtype=torch.float64))
    out = apply_affine(pts, matrix, shift, centre)
    assert torch.allclose((out - centre - shift).norm(dim=1), (pts - centre).norm(dim=1))
    assert torch.allclose(apply_affine(centre[None], matrix, shift, centre)[0], centre + shift)
    expected = (pts.numpy() - centre.numpy()) @ rot.numpy().T + centre.numpy() + shift.numpy()
    assert np.allclose(out.numpy(), expected)
    batched = apply_affine(torch.stack([pts, pts]), torch.stack([matrix, torch.eye(3, dtype=torch.float64)]), torch.stack([shift, torch.zeros(3, dtype=torch.float64)]), centre)
    assert torch.allclose(batched[0], out) and torch.allclose(batched[1], pts)
    with pytest.raises(ValueError, match="12 values"):
        affine_from_params(torch.zeros(9), 0.1, 2.0)
