"""File formats for the core mesh type: one module per format, each with read/write."""

from .inp import write_inp
from .surface import SURFACE_FORMATS, write_part_surfaces
from .usd import read_usd_parts, write_usd
from .vtu import MeshReadError, read_provenance, read_vtu, write_vtu

__all__ = [
    "MeshReadError",
    "SURFACE_FORMATS",
    "read_provenance",
    "read_usd_parts",
    "read_vtu",
    "write_inp",
    "write_part_surfaces",
    "write_usd",
    "write_vtu",
]
