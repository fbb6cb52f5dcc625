"""`snaptune mesh`: inference round trip on NIfTI and DICOM, outputs, and input checks."""

import json

import numpy as np
import torch
import pytest
import SimpleITK as sitk
from typer.testing import CliRunner

from snaptune.cli import app
from snaptune.io.dataset import read_case
from snaptune.io.image import read_image, write_image
from snaptune.io.vtu import read_vtu
from conftest import fast_phantoms
from snaptune.pipeline import InputError, check_ct, mesh_ct
from snaptune.snap.config import TrainConfig
from snaptune.snap.train import train

TINY = dict(input_size=32, base_width=4, levels=3, deep_supervision=1, template_resolution="coarse", val_fraction=0.5)


@pytest.fixture(scope="module")
def setup(tmp_path_factory):
    root = tmp_path_factory.mktemp("meshcmd")
    fast_phantoms(root / "data", 2, 9)
    train(TrainConfig(epochs=2, **TINY), root / "data", root / "run", progress=False)
    case = read_case(root / "data" / "case_0000")
    pts = np.concatenate(list(case.labels.values()))
    return root, case, (pts.min(0) + pts.max(0)) / 2


def _write_dicom(image: np.ndarray, grid, folder):
    folder.mkdir()
    img = sitk.GetImageFromArray(image.astype(np.int16))
    img.SetSpacing(grid.spacing)
    img.SetOrigin(grid.origin)
    img.SetDirection(tuple(np.asarray(grid.direction).reshape(-1)))
    d = np.asarray(grid.direction)
    writer = sitk.ImageFileWriter()
    writer.KeepOriginalImageUIDOn()
    for k in range(image.shape[0]):
        sl = img[:, :, k]
        pos = np.asarray(grid.origin) + d[:, 2] * grid.spacing[2] * k
        for tag, value in {
            "0008|0060": "CT", "0020|000d": "1.2.826.0.1.3680043.2.1125.2", "0020|000e": "1.2.826.0.1.3680043.2.1125.1",
            "0008|0018": f"1.2.826.0.1.3680043.2.1125.3.{k + 1}", "0020|0013": str(k + 1),
            "0020|0032": "\\".join(f"{v:.6f}" for v in pos),
            "0020|0037": "\\".join(f"{v:.6f}" for v in np.concatenate([d[:, 0], d[:, 1]])),
            "0018|0050": f"{grid.spacing[2]:.6f}", "0028|1052": "0", "0028|1053": "1",
        }.items():
            sl.SetMetaData(tag, value)
        writer.SetFileName(str(folder / f"slice_{k:04d}.dcm"))
        writer.Execute(sl)


def test_mesh_from_nifti_and_dicom(setup, tmp_path):
    root, case, centre = setup
    image, grid = read_image(case.image)
    results = {}
    for name, source in (("nifti", case.image), ("dicom", tmp_path / "dicom")):
        if name == "dicom":
            _write_dicom(image, grid, source)
        summary = mesh_ct(source, tmp_path / name, model=root / "run", centre_mm=centre)
        out = tmp_path / name
        assert (out / "mesh.vtu").is_file() and (out / "mesh.inp").is_file() and (out / "overlay.png").is_file()
        assert sorted(p.stem for p in (out / "surfaces").glob("*.vtp")) == sorted(case.labels)
        assert set(summary["timings"]) >= {"load", "preprocess", "snap", "export", "total"}
        assert summary["quality"]["all"]["inverted"] == 0
        assert json.loads((out / "summary.json").read_text())["crop_centre_mm"] == pytest.approx(list(centre))
        results[name] = read_vtu(out / "mesh.vtu").points
    # the same scan through NIfTI or DICOM gives the same mesh (world mm)
    assert np.abs(results["nifti"] - results["dicom"]).max() < 0.05
    # the mesh lies on the root: within a few mm of the labels
    pts = results["nifti"]
    assert np.linalg.norm(pts.mean(0) - np.concatenate(list(case.labels.values())).mean(0)) < 15.0


@pytest.mark.parametrize(
    "make, words",
    [
        (lambda: np.zeros((60, 60, 60)), "constant"),
        (lambda: np.full((60, 60, 60), np.nan), "NaN"),
        (lambda: np.random.default_rng(0).uniform(0, 100, (60, 60, 60)), "Hounsfield"),
        (lambda: np.random.default_rng(0).uniform(-1000, 800, (20, 60, 60)), "too small"),
    ],
)
def test_bad_images_are_rejected(make, words):
    with pytest.raises(InputError, match=words):
        check_ct(make(), (1.0, 1.0, 1.0))


def test_cli_errors(setup, tmp_path):
    root, case, centre = setup
    runner = CliRunner()
    noise = tmp_path / "noise.nii.gz"
    image, grid = read_image(case.image)
    write_image(np.random.default_rng(1).uniform(-1000, 1000, image.shape).astype(np.int16), grid, noise)
    r = runner.invoke(app, ["mesh", str(noise), "--out", str(tmp_path / "o"), "--model", str(root / "run")])
    assert r.exit_code == 2 and ("no plausible aortic root" in r.stderr or "no contrast-enhanced blood" in r.stderr)
    assert not (tmp_path / "o" / "mesh.vtu").exists()
    r = runner.invoke(app, ["mesh", str(tmp_path / "missing.nii.gz"), "--out", str(tmp_path / "o")])
    assert r.exit_code == 2 and "does not exist" in r.stderr
    r = runner.invoke(app, ["mesh", str(case.image), "--out", str(tmp_path / "o"), "--center", *map(str, centre), "--model", str(tmp_path)])
    assert r.exit_code == 2 and "no snap model" in r.stderr
    if not torch.cuda.is_available():
        r = runner.invoke(app, ["mesh", str(case.image), "--out", str(tmp_path / "o"), "--device", "cuda"])
        assert r.exit_code == 2 and "CUDA is not available" in r.stderr
    flat = tmp_path / "flat.nii.gz"
    write_image(np.zeros_like(image), grid, flat)
    r = runner.invoke(app, ["mesh", str(flat), "--out", str(tmp_path / "o"), "--center", "0", "0", "0"])
    assert r.exit_code == 2 and "constant" in r.stderr


def test_mesh_finds_the_root_by_itself(setup, tmp_path):
    root, case, centre = setup
    summary = mesh_ct(case.image, tmp_path, model=root / "run")
    assert summary["roi"]["source"] == "locator" and summary["roi"]["confidence"] > 0.3
    assert np.linalg.norm(np.array(summary["crop_centre_mm"]) - centre) < 10.0
    assert "locate" in summary["timings"]
    r = CliRunner().invoke(app, ["locate", str(case.image)])
    assert r.exit_code == 0 and np.linalg.norm(np.array(json.loads(r.stdout)["centre_mm"]) - centre) < 10.0
