"""Shared fixtures: templates are built once per session (they are deterministic); every test starts
from the same random state, so a random draw that exposes a bug fails every run, not one in many."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from snaptune.mesh import CellBlock, Component, Mesh
from snaptune.template import TemplateParams, build_template


@pytest.fixture(autouse=True)
def _seeded() -> None:
    torch.manual_seed(0)
    np.random.seed(0)


@pytest.fixture(scope="session")
def template() -> Mesh:
    return build_template(TemplateParams())


@pytest.fixture(scope="session")
def coarse_template() -> Mesh:
    return build_template(TemplateParams(resolution="coarse"))


UNIT_CUBE = np.array(
    [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]], dtype=np.float64
)


@pytest.fixture
def mixed_mesh() -> Mesh:
    """Two hexes (tissue) sharing a face plus one tetrahedron (calcium) on top."""
    pts = np.concatenate([UNIT_CUBE, UNIT_CUBE[4:] + [0, 0, 1], [[0.5, 0.5, 2.8]]])
    hexes = np.array([[0, 1, 2, 3, 4, 5, 6, 7], [4, 5, 6, 7, 8, 9, 10, 11]])
    tet = np.array([[8, 9, 10, 12]])
    return Mesh(
        points=pts,
        blocks=[CellBlock("hexahedron", hexes), CellBlock("tetra", tet)],
        component=[0, 0, 1],
        components=[Component("wall", base_faces=[[0, 3, 2, 1]]), Component("calcium_1", "calcium", [[8, 9, 12]])],
        thickness_dir=[[0, 0, 1], [0, 0, 1], [0, 0, 0]],
        node_sets={"bottom": [0, 1, 2, 3]},
        surfaces={"top": [[1, 2]]},
    )


def fast_phantoms(folder, n: int, seed: int, **overrides):
    """``n`` quick phantoms (1.0 mm in-plane, 1.4–1.5 mm slices, 170 mm field of view, coarse GT
    mesh, no calcium) in ``folder`` — the small datasets of the snap, locate and mesh tests."""
    from snaptune.phantom import PhantomConfig, generate

    settings = dict(inplane_spacing=(1.0, 1.0), slice_spacing=(1.4, 1.5), fov=(170.0, 171.0), resolution="coarse", calcium="none")
    generate(folder, n, seed, PhantomConfig(**{**settings, **overrides}), progress=False)
    return folder
