"""Report stage: pictures of meshes (and, later, of results) for people to look at."""

from .figures import render_overview, to_pyvista

__all__ = ["render_overview", "to_pyvista"]
