"""Phantoms: image, labels, calcium mask and GT mesh agree in world mm; determinism; layout."""

import hashlib
import json
import shutil

import numpy as np
import pytest
import torch

from snaptune.config import ConfigError
from snaptune.evaluate import quality_report
from snaptune.geometry.diffeo import sample
from snaptune.io.dataset import DatasetError, list_cases, read_case, read_label_points
from snaptune.io.image import read_image
from snaptune.io.vtu import read_vtu
from snaptune.mesh import triangulate
from snaptune.phantom import PhantomConfig, generate

FAST = dict(inplane_spacing=(1.0, 1.0), slice_spacing=(1.25, 1.5), fov=(170.0, 172.0), resolution="coarse")
SEED = 11


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    out = tmp_path_factory.mktemp("phantoms")
    generate(out, 3, SEED, PhantomConfig(calcium="heavy", **FAST), progress=False)
    return out


def _sha(path):
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _vertex_normals(points, tri):
    fn = np.cross(points[tri[:, 1]] - points[tri[:, 0]], points[tri[:, 2]] - points[tri[:, 0]])
    vn = np.zeros_like(points)
    for k in range(3):
        np.add.at(vn, tri[:, k], fn)
    ids = np.unique(tri)
    return ids, vn[ids] / np.linalg.norm(vn[ids], axis=1, keepdims=True)


def test_layout_and_record(dataset):
    cases = list_cases(dataset)
    assert [c.name for c in cases] == ["case_0000", "case_0001", "case_0002"]
    for c in cases:
        case = read_case(c)
        assert sorted(case.labels) == ["aorta", "leaflet_1", "leaflet_2", "leaflet_3", "lv"]
        assert case.calcium is not None and case.mesh is not None
        meta = case.meta
        for key in ("seed", "template_params", "image", "pose", "intensities_hu", "generator_version", "calcium"):
            assert key in meta
        assert meta["seed"] == SEED
        image, grid = read_image(case.image)
        assert image.dtype == np.int16
        assert np.allclose(grid.spacing, meta["image"]["spacing_xyz_mm"], atol=1e-5)
        fov = np.array(grid.shape[::-1]) * np.array(grid.spacing)
        assert np.all(fov > 160.0)  # larger than the 160 mm crop
    assert not any(p.name.startswith(".") for p in dataset.iterdir())  # no partial folders left


def test_orientations_vary(dataset):
    directions = {json.dumps(read_case(c).meta["image"]["direction"]) for c in list_cases(dataset)}
    assert len(directions) >= 2


def test_labels_sit_on_the_blood_tissue_edge(dataset):
    """Along the label surface normals: blood outside, tissue inside, the edge in between."""
    for c in list_cases(dataset):
        case = read_case(c)
        image, grid = read_image(case.image)
        mesh = read_vtu(case.mesh)
        hu = case.meta["intensities_hu"]
        img = torch.as_tensor(image.astype(np.float32))[None, None]

        def at(world):
            vox = grid.world_to_voxel(torch.as_tensor(world)).float()
            return sample(img, vox[None])[0, :, 0].numpy()

        for name in ("aorta", "lv"):
            comp = mesh.components[mesh.component_index(name)]
            ids, n = _vertex_normals(mesh.points, triangulate(comp.base_faces))
            p = mesh.points[ids]
            assert np.allclose(np.sort(case.labels[name], axis=0), np.sort(p, axis=0))  # label = mesh base surface
            blood, edge, tissue = (np.median(at(p + d * n)) for d in (2.0, 0.0, -0.75))
            assert blood > tissue + 100  # lumen brighter than wall / myocardium
            assert abs(blood - hu["blood"]) < 60
            assert tissue < edge < blood
            assert abs(edge - 0.5 * (blood + tissue)) < 0.25 * (blood - tissue)


def test_calcium_is_bright_and_on_the_tissue(dataset):
    for c in list_cases(dataset):
        case = read_case(c)
        image, grid = read_image(case.image)
        mask, mgrid = read_image(case.calcium)
        assert mask.dtype == np.uint8 and mgrid == grid
        if case.meta["calcium"]["nodules"]:
            assert mask.sum() > 0
            assert image[mask > 0].mean() > case.meta["intensities_hu"]["blood"]
            k, j, i = np.nonzero(mask)
            world = grid.voxel_to_world(torch.as_tensor(np.stack([i, j, k], 1), dtype=torch.float64)).numpy()
            mesh = read_vtu(case.mesh)
            from scipy.spatial import cKDTree

            dist, _ = cKDTree(mesh.points).query(world)
            assert np.percentile(dist, 90) < 4.0  # deposits touch the root (mesh nodes within mm)


def test_ground_truth_mesh_is_valid(dataset):
    for c in list_cases(dataset):
        report = quality_report(read_vtu(read_case(c).mesh))
        assert report["all"]["inverted"] == 0


def test_same_seed_same_bytes_any_workers(dataset, tmp_path):
    generate(tmp_path, 2, SEED, PhantomConfig(calcium="heavy", **FAST), workers=2, progress=False)
    for name in ("case_0000", "case_0001"):
        for f in ("image.nii.gz", "calcium.nii.gz"):
            assert _sha(tmp_path / name / f) == _sha(dataset / name / f)


def test_bad_arguments(tmp_path):
    with pytest.raises(ValueError, match="--n"):
        generate(tmp_path, 0, 1, PhantomConfig())
    with pytest.raises(ValueError, match="--workers"):
        generate(tmp_path, 1, 1, PhantomConfig(), workers=0)
    with pytest.raises(ConfigError, match="fov"):
        PhantomConfig.create(fov=(100.0, 120.0))
    with pytest.raises(ConfigError, match="calcium"):
        PhantomConfig.create(calcium="lots")


def test_dataset_reader_accepts_label_formats(dataset, tmp_path):
    import pyvista as pv

    case_dir = tmp_path / "mine"
    shutil.copytree(dataset / "case_0000", case_dir)
    for f in ("mesh.vtu", "mesh.vtu.json", "case.json", "calcium.nii.gz"):
        (case_dir / f).unlink()  # only image and labels are required
    labels = case_dir / "labels"
    surf = pv.read(labels / "aorta.vtp")
    surf.save(labels / "aorta_stl.stl")
    surf.save(labels / "aorta_ply.ply")
    np.save(labels / "aorta_npy.npy", np.asarray(surf.points))
    case = read_case(case_dir)
    rows = lambda a: a[np.lexsort(np.round(a, 3).T[::-1])]  # noqa: E731  (order-free comparison)
    for name in ("aorta_stl", "aorta_ply", "aorta_npy"):
        assert case.labels[name].shape == case.labels["aorta"].shape
        assert np.allclose(rows(case.labels[name]), rows(case.labels["aorta"]), atol=1e-4)  # STL stores float32
    assert case.calcium is None and case.mesh is None
    np.save(labels / "broken.npy", np.zeros((4, 2)))
    with pytest.raises(DatasetError, match=r"\(N, 3\)"):
        read_label_points(labels / "broken.npy")
    (case_dir / "image.nii.gz").unlink()
    with pytest.raises(DatasetError, match="no image"):
        read_case(case_dir)
