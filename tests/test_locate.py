"""Automatic region of interest: overview geometry, soft peak, locator training/resume, no-heart errors."""

import numpy as np
import pytest
import torch

from snaptune.geometry.diffeo import identity_grid
from snaptune.geometry.grid import ImageGrid
from snaptune.io.image import read_image
from snaptune.locate import NoHeartError, load_locator, locate_root
from snaptune.locate.config import LocatorConfig
from snaptune.locate.locator import LocatorNet, peak_centre
from snaptune.locate.overview import overview, overview_grid
from snaptune.locate.train import draw_patch, heatmap_loss, prepare, train_locator
from conftest import fast_phantoms

TINY = dict(base_width=4, levels=3, patch=32, batch=2, steps=16, val_every=8, checkpoint_every=4, lr=3e-3)


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    return fast_phantoms(tmp_path_factory.mktemp("locdata"), 2, 31)


def _ball_image():
    """A 10 mm ball of 400 HU at a known world point in an anisotropic, axis-flipped scan."""
    grid = ImageGrid((60, 90, 80), (0.8, 0.7, 1.5), (40.0, -20.0, 100.0), np.diag([-1.0, 1.0, -1.0]))
    centre = np.array([5.0, 12.0, 60.0])
    world = grid.voxel_to_world(identity_grid(grid.shape, torch.float64)).numpy()
    image = np.where(np.linalg.norm(world - centre, axis=-1) < 10.0, 400.0, -100.0).astype(np.float32)
    return image, grid, centre


def test_overview_covers_the_scan_and_keeps_world_positions():
    image, grid, centre = _ball_image()
    hu, ov = overview(image, grid)
    assert ov.spacing == (4.0, 4.0, 4.0) and np.allclose(ov.direction, np.eye(3))
    extent = ov.voxel_size_xyz() * 4.0
    scan = np.abs(np.asarray(grid.direction) @ (grid.voxel_size_xyz() * np.asarray(grid.spacing)))
    assert np.all(extent >= np.maximum(scan + 32.0 - 1e-6, 256.0 - 1e-6)) and np.all(extent < np.maximum(scan + 36.0, 256.0) + 1e-6)
    # the ball's centre of mass is where it was, in world mm
    w = (hu + 100.0).clamp_min(0.0).numpy()  # the ball above the -100 HU background (air margin: 0)
    pts = ov.voxel_to_world(identity_grid(ov.shape, torch.float64)).numpy()
    com = (pts * w[..., None]).reshape(-1, 3).sum(0) / w.sum()
    assert np.linalg.norm(com - centre) < 1.0
    assert overview_grid(grid).shape == ov.shape


def test_peak_centre_is_subvoxel_and_confidence_is_the_local_mass():
    c = torch.tensor([10.3, 7.6, 12.2])
    vox = identity_grid((20, 16, 24))
    logits = -((vox - c) ** 2).sum(-1) / (2 * 1.0**2)
    centre, conf = peak_centre(logits[None])
    assert torch.allclose(centre[0], c, atol=0.02)
    assert 0.95 < float(conf[0]) <= 1.0
    flat = torch.zeros(1, 20, 16, 24)  # no information: the mass near any point is small
    assert float(peak_centre(flat)[1][0]) < 0.02


def test_network_accepts_any_size_and_the_loss_is_minimal_at_the_target():
    net = LocatorNet(LocatorConfig(**TINY))
    assert net(torch.rand(1, 1, 23, 30, 17)).shape == (1, 23, 30, 17)
    q = torch.softmax(torch.randn(1, 5 * 6 * 7), 1).reshape(1, 5, 6, 7)
    best = heatmap_loss(torch.log(q), q)
    assert best < heatmap_loss(torch.zeros_like(q), q) and best < heatmap_loss(torch.log(q) + 0.3 * torch.randn_like(q), q)


def test_training_patches_put_the_target_on_the_root(data):
    cases = prepare(data, 4.0, progress=False)
    cfg = LocatorConfig(**TINY)
    x, q = draw_patch(cases[0], cfg, np.random.default_rng(0))
    assert x.shape == q.shape == (32, 32, 32) and float(q.sum()) == pytest.approx(1.0)
    assert 0.0 <= float(x.min()) and float(x.max()) <= 1.0
    # the heat map's peak holds contrast blood or the root's tissue (not lung or air)
    peak = np.unravel_index(int(q.argmax()), q.shape)
    assert float(x[peak]) > 0.45  # window value of -100 HU


def test_locator_training_lowers_the_loss_and_resumes_exactly(data, tmp_path):
    cfg = LocatorConfig(**TINY)
    full = train_locator(cfg, data, tmp_path / "full", progress=False)
    part = train_locator(cfg, data, tmp_path / "part", max_steps=8, progress=False)
    assert part["step"] == 8
    resumed = train_locator(cfg, data, tmp_path / "part", resume=True, progress=False)
    assert resumed["step"] == full["step"] == 16
    rows = lambda run: [r.split(",")[1] for r in (tmp_path / run / "log.csv").read_text().splitlines()[1:]]
    assert rows("full") == rows("part")
    losses = np.array(rows("full"), dtype=float)
    assert losses[-4:].mean() < losses[:4].mean()
    net = load_locator(tmp_path / "full")
    assert isinstance(net, LocatorNet)
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    events = EventAccumulator(str(tmp_path / "part" / "tb")).Reload()
    assert [e.step for e in events.Scalars("loss")] == list(range(1, 17))


def test_shipped_locator_finds_the_root_of_unseen_phantoms(data):
    from snaptune.io.dataset import read_case
    from snaptune.io.dataset import root_centre

    net = load_locator()
    for folder in sorted(p for p in data.iterdir() if p.is_dir()):
        case = read_case(folder)
        image, grid = read_image(case.image)
        found = locate_root(image, grid, net)
        assert np.linalg.norm(found.centre_mm - root_centre(case.labels)) < 10.0
        assert found.confidence > 0.3 and found.blood_hu > 150.0


def test_noise_is_not_a_heart():
    rng = np.random.default_rng(3)
    grid = ImageGrid((100, 100, 100), (1.5, 1.5, 1.5))
    noise = rng.uniform(-1000.0, 1000.0, grid.shape).astype(np.float32)
    with pytest.raises(NoHeartError, match="no plausible aortic root|no contrast-enhanced blood"):
        locate_root(noise, grid)
    water = np.full(grid.shape, 0.0, np.float32) + rng.normal(0.0, 20.0, grid.shape).astype(np.float32)
    with pytest.raises(NoHeartError):
        locate_root(water, grid)


def test_hu_remap_is_monotone_and_keeps_tissue_order():
    from snaptune.locate.train import remap_hu

    hu = torch.linspace(-1100.0, 2000.0, 3101)
    for seed in range(5):
        out = remap_hu(hu, np.random.default_rng(seed), 80.0)
        assert torch.all(out[1:] >= out[:-1] - 1e-3)  # monotone: air < fat < tissue < blood < bone stays
        assert float((out - hu)[(hu > -1000) & (hu < 1200)].abs().max()) < 80.0 + 0.15 * 1200 + 1.0
