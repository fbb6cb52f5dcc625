"""The core mesh type shared by every stage, and its topology helpers."""

from .core import NODES_PER_CELL, CellBlock, Component, Mesh
from .topology import boundary_faces, locate_faces, surface_triangles, triangulate

__all__ = ["CellBlock", "Component", "Mesh", "NODES_PER_CELL", "boundary_faces", "locate_faces", "surface_triangles", "triangulate"]
