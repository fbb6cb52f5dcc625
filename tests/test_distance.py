"""Chamfer and Hausdorff: KD-tree + gather equals brute force, values and gradients."""

import numpy as np
import pytest
import torch
from scipy.spatial.distance import directed_hausdorff

from snaptune.evaluate.accuracy import surface_distances
from snaptune.geometry.distance import chamfer, hausdorff, multiclass_chamfer


def brute(a, b, squared=True, symmetric=True):
    d = torch.cdist(a, b)
    d = d**2 if squared else d
    ab = d.min(dim=1).values.mean()
    return 0.5 * (ab + d.min(dim=0).values.mean()) if symmetric else ab


@pytest.mark.parametrize("squared", [True, False])
@pytest.mark.parametrize("symmetric", [True, False])
def test_values_and_gradients_equal_brute_force(squared, symmetric):
    g = torch.Generator().manual_seed(0)
    a0 = torch.randn(700, 3, generator=g, dtype=torch.float64) * 10
    b0 = torch.randn(500, 3, generator=g, dtype=torch.float64) * 10 + 1
    a1, b1 = a0.clone().requires_grad_(True), b0.clone().requires_grad_(True)
    a2, b2 = a0.clone().requires_grad_(True), b0.clone().requires_grad_(True)
    ours = chamfer(a1, b1, squared, symmetric)
    ref = brute(a2, b2, squared, symmetric)
    assert abs(ours.item() - ref.item()) < 1e-6
    ours.backward()
    ref.backward()
    assert torch.allclose(a1.grad, a2.grad, atol=1e-9) and torch.allclose(b1.grad, b2.grad, atol=1e-9)


def test_multiclass_is_the_class_mean():
    xs = [torch.randn(50, 3), torch.randn(80, 3) + 3]
    ys = [torch.randn(60, 3), torch.randn(40, 3) + 3]
    expected = (chamfer(xs[0], ys[0]) + chamfer(xs[1], ys[1])) / 2
    assert torch.allclose(multiclass_chamfer(xs, ys), expected)
    with pytest.raises(ValueError, match="number of classes"):
        multiclass_chamfer(xs, ys[:1])


def test_hausdorff_equals_scipy_both_ways():
    rng = np.random.default_rng(5)
    a, b = rng.normal(size=(400, 3)) * 5, rng.normal(size=(300, 3)) * 5 + 2
    ref = max(directed_hausdorff(a, b)[0], directed_hausdorff(b, a)[0])
    assert hausdorff(torch.tensor(a), torch.tensor(b)).item() == pytest.approx(ref, abs=1e-9)
    assert hausdorff(torch.tensor(b), torch.tensor(a)).item() == pytest.approx(ref, abs=1e-9)


def test_identical_sets_and_surface_metrics():
    a = torch.randn(100, 3, dtype=torch.float64, requires_grad=True)
    d = chamfer(a, a.detach().clone(), squared=False)
    d.backward()
    assert d.item() == 0.0 and torch.isfinite(a.grad).all()
    rng = np.random.default_rng(1)
    pred = {"aorta": rng.normal(size=(200, 3)), "lv": rng.normal(size=(100, 3))}
    label = {"aorta": pred["aorta"] + [1.0, 0, 0], "lv": pred["lv"].copy(), "extra": np.zeros((3, 3))}
    m = surface_distances(pred, label)
    assert m["lv"]["cd"] == 0.0 and m["lv"]["hd"] == 0.0
    assert 0 < m["aorta"]["cd"] <= 1.0 and m["aorta"]["hd"] <= 1.0 + 1e-12
    assert m["mean"]["cd"] == pytest.approx((m["aorta"]["cd"] + m["lv"]["cd"]) / 2)
