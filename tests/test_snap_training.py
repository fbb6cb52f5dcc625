"""Snap training: preprocessing geometry, loss goes down, resume is exact."""

import numpy as np
import pytest
import torch

from snaptune.geometry.grid import ImageGrid
from conftest import fast_phantoms
from snaptune.snap.config import TrainConfig
from snaptune.snap.model import SnapModel
from snaptune.snap.network import SnapUNet
from snaptune.snap.preprocess import normalise, resample
from snaptune.snap.train import init_weights, train

TINY = dict(input_size=32, base_width=4, levels=3, deep_supervision=1, lr=3e-3, template_resolution="coarse",
            checkpoint_every=3, val_fraction=0.5, dropout=0.1)


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    return fast_phantoms(tmp_path_factory.mktemp("snapdata"), 2, 5)


def test_resample_is_exact_on_the_same_grid_and_follows_world_mm():
    grid = ImageGrid((10, 12, 14), (1.0, 1.5, 2.0), (5.0, -3.0, 7.0), np.diag([-1.0, 1.0, 1.0]))
    image = np.random.default_rng(0).normal(size=grid.shape).astype(np.float32)
    assert torch.allclose(resample(image, grid, grid), torch.as_tensor(image), atol=1e-5)
    # the same data stored with the x axis reversed is the same image in world mm
    flipped = ImageGrid(grid.shape, grid.spacing, tuple(grid.voxel_to_world(torch.tensor([13.0, 0, 0], dtype=torch.float64)).numpy()), np.diag([1.0, 1.0, 1.0]))
    assert torch.allclose(resample(image[:, :, ::-1].copy(), flipped, grid), torch.as_tensor(image), atol=1e-5)
    assert normalise(torch.tensor([-1000.0, -158.0, 353.0, 864.0, 3000.0])).tolist() == pytest.approx([0, 0, 0.5, 1, 1])


@pytest.mark.parametrize("affine", [False, True])
def test_untrained_network_predicts_identity(affine):
    net = SnapUNet(base=4, levels=3, affine=affine)
    outs, params = net(torch.rand(1, 1, 32, 32, 32), (46, 46, 46), 3, 128)
    assert all(o.shape == (1, 3, 46, 46, 46) and torch.all(o == 0) for o in outs)
    assert (params is None) if not affine else (params.shape == (1, 12) and torch.all(params == 0))
    # so the untrained model returns the template exactly where it is placed in the crop
    model = SnapModel(TrainConfig(affine=affine, **TINY))
    crop = model.reference_crop([5.0, -10.0, 40.0])
    vertices = model(torch.rand(1, 1, 32, 32, 32), crop)[0][0]
    placed = crop.voxel_to_world(model.initial_vertices(crop).double()).float()
    assert torch.allclose(vertices, placed, atol=1e-4)


def test_affine_head_moves_the_mesh_rigidly_when_set_to_a_translation():
    model = SnapModel(TrainConfig(affine=True, **TINY))
    with torch.no_grad():
        model.net.affine.bias[9:] = torch.tensor([1.0, -0.5, 2.0])  # (x, y, z) in units of 2 reference voxels
    crop = model.reference_crop([0.0, 0.0, 0.0])
    vertices = model(torch.rand(1, 1, 32, 32, 32), crop)[0][0]
    placed = crop.voxel_to_world(model.initial_vertices(crop).double()).float()
    step = model.cfg.crop_mm / 128 * 2.0
    assert torch.allclose(vertices - placed, torch.tensor([1.0, -0.5, 2.0]) * step, atol=1e-4)


@pytest.mark.parametrize("affine", [False, True])
def test_training_lowers_the_loss(data, tmp_path, affine):
    cfg = TrainConfig(epochs=12, lr_schedule="constant", intensity_aug=False, jitter_mm=0.0, rotation_deg=0.0, scale=0.0, affine=affine, **TINY)
    train(cfg, data, tmp_path, progress=False)
    rows = (tmp_path / "log.csv").read_text().splitlines()[1:]
    chamfer = [float(r.split(",")[3]) for r in rows]
    assert len(chamfer) == 12 and np.mean(chamfer[-3:]) < 0.9 * np.mean(chamfer[:3])
    assert (tmp_path / "best.pt").is_file() and (tmp_path / "last.pt").is_file()


def test_resume_continues_exactly(data, tmp_path):
    cfg = TrainConfig(epochs=3, **TINY)  # 3 epochs x 1 training case = 3 steps... with augmentation
    full = train(cfg.model_copy(update={"epochs": 6}), data, tmp_path / "full", progress=False)
    part = train(cfg.model_copy(update={"epochs": 6}), data, tmp_path / "part", max_steps=3, progress=False)
    assert part["step"] == 3
    resumed = train(cfg.model_copy(update={"epochs": 6}), data, tmp_path / "part", resume=True, progress=False)
    assert resumed["step"] == full["step"] == 6
    a = torch.load(tmp_path / "full" / "last.pt", weights_only=False)["model"]
    b = torch.load(tmp_path / "part" / "last.pt", weights_only=False)["model"]
    # same trajectory: same losses in the log, parameters equal to float32 rounding (oneDNN may
    # pick another summation order in a fresh process)
    assert all(torch.allclose(a[k], b[k], rtol=0, atol=1e-5) for k in a)
    losses = lambda run: [r.split(",")[2] for r in (tmp_path / run / "log.csv").read_text().splitlines()[1:]]  # noqa: E731
    assert losses("full") == losses("part")
    with pytest.raises(FileNotFoundError, match="cannot resume"):
        train(cfg, data, tmp_path / "none", resume=True, progress=False)


def test_augmentation_warp_moves_image_and_labels_together():
    from snaptune.snap.augment import RandomWarp
    from snaptune.snap.preprocess import crop_grid

    crop = crop_grid([10.0, -5.0, 30.0], size=64, spacing=2.5)
    warp = RandomWarp(np.random.default_rng(4), crop, max_mm=6.0)
    pts = torch.as_tensor(np.random.default_rng(5).uniform(-50, 50, (200, 3)) + [10.0, -5.0, 30.0])
    assert (warp.forward(warp.inverse(pts)) - pts).norm(dim=1).max() < 0.1  # mm
    assert (warp.inverse(pts) - pts).norm(dim=1).max() > 1.0  # it does deform
    # a bright ball at p in the source image appears at phi^-1(p) in the warped crop
    source = ImageGrid((80, 80, 80), (2.0, 2.0, 2.0), (-70.0, -85.0, -50.0))
    p = torch.tensor([[18.0, 2.0, 35.0]], dtype=torch.float64)
    centres = source.voxel_to_world(torch.as_tensor(np.stack(np.meshgrid(*[np.arange(80)] * 3, indexing="ij"), -1)[..., ::-1].reshape(-1, 3).copy(), dtype=torch.float64))
    ball = ((centres - p).norm(dim=1) < 6.0).float().reshape(80, 80, 80) * 1000.0
    fine = crop_grid([10.0, -5.0, 30.0], size=128, spacing=1.25)
    warped = resample(ball, source, fine, warp.forward)
    k, j, i = np.nonzero(warped.numpy() > 500)
    found = fine.voxel_to_world(torch.as_tensor(np.stack([i, j, k], 1).mean(0), dtype=torch.float64))
    assert (found - warp.inverse(p)[0]).norm() < 0.6


@pytest.mark.parametrize("mode", ["smooth", "surface"])
def test_smooth_and_surface_modes_train_and_fine_tune_from_vol(data, tmp_path, mode):
    vol = train(TrainConfig(epochs=2, **TINY), data, tmp_path / "vol", progress=False)
    assert vol["step"] == 2
    cfg = TrainConfig(epochs=3, mode=mode, init=str(tmp_path / "vol" / "last.pt"), **TINY)
    train(cfg, data, tmp_path / mode, progress=False)
    rows = [r.split(",") for r in (tmp_path / mode / "log.csv").read_text().splitlines()[1:]]
    assert len(rows) == 3 and all(float(r[4]) >= 0.0 for r in rows)
    # starting from the vol weights: the first fine-tuning step sees vol's deformation, not the identity
    init = torch.load(tmp_path / "vol" / "last.pt", weights_only=False)["model"]
    assert any(float(v.abs().sum()) > 0 for k, v in init.items() if "heads" in k)
    with pytest.raises(FileNotFoundError, match="init checkpoint"):
        train(cfg.model_copy(update={"init": str(tmp_path / "missing.pt")}), data, tmp_path / "x", progress=False)


def test_fine_tuning_adds_an_affine_head_to_a_model_trained_without_one(data, tmp_path):
    train(TrainConfig(epochs=2, **TINY), data, tmp_path / "vol", progress=False)
    init = str(tmp_path / "vol" / "last.pt")
    cfg = TrainConfig(epochs=1, affine=True, init=init, **TINY)
    model = SnapModel(cfg)
    init_weights(model, torch.load(init, weights_only=False)["model"], init)
    old = SnapModel(TrainConfig(epochs=1, **TINY))
    old.load_state_dict(torch.load(init, weights_only=False)["model"])
    model.eval(), old.eval()
    x, crop = torch.rand(1, 1, 32, 32, 32), model.reference_crop([0.0, 0.0, 0.0])
    assert torch.allclose(model(x, crop)[0][0], old(x, crop)[0][0], atol=1e-5)  # starts as the old model
    assert train(cfg, data, tmp_path / "aff", progress=False)["step"] == 1
    with pytest.raises(ValueError, match="does not fit this network"):
        train(cfg.model_copy(update={"base_width": 6}), data, tmp_path / "wide", progress=False)


@pytest.mark.parametrize("factor", [2, 3])
def test_widening_keeps_the_network_function(factor):
    """Net2Net: a network grown to factor x its base width predicts the same control values, affine map and mesh."""
    cfg = TrainConfig(**{**TINY, "affine": True, "deep_supervision": 2, "levels": 4})
    old = SnapModel(cfg).eval()
    with torch.no_grad():  # heads start at zero: give them (and every norm) values, so each path counts
        for name, p in old.net.named_parameters():
            if name.startswith(("heads", "affine")) or "norm" in name:
                p.add_(torch.randn_like(p) * 0.2)
    wide = SnapModel(cfg.model_copy(update={"base_width": factor * cfg.base_width})).eval()
    init_weights(wide, old.state_dict(), "base-4 model")
    assert sum(p.numel() for p in wide.net.parameters()) > 3 * sum(p.numel() for p in old.net.parameters())
    x, crop = torch.rand(1, 1, 32, 32, 32), old.reference_crop([10.0, -20.0, 30.0])
    with torch.no_grad():
        (ctrl_old, aff_old), (ctrl_new, aff_new) = (m.net(x, m.control.shape, m.control.spacing, 128) for m in (old, wide))
        v_old, v_new = old(x, crop)[0][0], wide(x, crop)[0][0]
    assert aff_old.abs().max() > 0.01 and torch.allclose(aff_new, aff_old, atol=1e-5)
    assert len(ctrl_new) == 3
    for a, b in zip(ctrl_old, ctrl_new):
        assert a.abs().max() > 0.1 and torch.allclose(a, b, atol=1e-5)
    assert (v_new - v_old).norm(dim=1).max() < 1e-3  # mm
    with pytest.raises(ValueError, match="whole multiple"):
        init_weights(SnapModel(cfg.model_copy(update={"base_width": 6})), old.state_dict(), "base-4 model")


def test_device_cuda_trains_on_a_gpu_or_is_a_clear_error(data, tmp_path):
    if torch.cuda.is_available():  # a GPU machine: one step on it, the checkpoint loads on CPU
        assert train(TrainConfig(epochs=1, **TINY), data, tmp_path, device="cuda", progress=False)["step"] == 1
        assert torch.load(tmp_path / "last.pt", map_location="cpu", weights_only=False)["step"] == 1
    else:
        with pytest.raises(ValueError, match="CUDA is not available"):
            train(TrainConfig(epochs=1, **TINY), data, tmp_path, device="cuda", progress=False)


def test_two_process_ddp_training_with_torchrun(data, tmp_path):
    """torchrun --nproc_per_node 2 (Gloo on CPU): both ranks step together, rank 0 logs and checkpoints."""
    import subprocess
    import sys

    cfg = tmp_path / "tiny.yaml"
    cfg.write_text("\n".join(f"{k}: {v}" for k, v in {**TINY, "epochs": 3}.items()))
    cmd = [sys.executable, "-m", "torch.distributed.run", "--standalone", "--nproc_per_node", "2", "-m", "snaptune",
           "train", str(cfg), "--data", str(data), "--out", str(tmp_path / "run")]
    env = {**__import__("os").environ, "OMP_NUM_THREADS": "1"}
    done = subprocess.run(cmd, capture_output=True, text=True, encoding="utf-8", errors="replace", timeout=600, env=env)
    assert done.returncode == 0, done.stderr[-2000:]
    rows = (tmp_path / "run" / "log.csv").read_text().splitlines()[1:]
    assert len(rows) == 3
    import json

    assert json.loads((tmp_path / "run" / "config.json").read_text())["world_size"] == 2
    state = torch.load(tmp_path / "run" / "last.pt", weights_only=False)
    assert state["step"] == 3 and not any(k.startswith("net.module") for k in state["model"])
